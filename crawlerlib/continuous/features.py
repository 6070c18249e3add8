"""Feature maps: turn a continuous state into a vector a linear learner can weigh.

Introduced in lesson 07. A grid world gives every state its own row in a
Q-table; a continuous state (the mountain car's position and velocity) never
repeats exactly, so we describe it by *features* instead and learn one weight
per feature and action. Two classic maps, both from the Teachingbox:

* :class:`TileCoder` (CMAC): several coarse grids laid over the state space,
  each shifted a little; a state switches on one tile per grid. Nearby states
  share most tiles, so what is learned in one spreads to its neighbours.
* :class:`RBFFeatures`: radial basis functions, a smooth bump around each
  centre; a state activates every bump by how close it is.

Every feature map has ``n_features``, ``dims`` (the length of a state) and
``active(states) -> (indices, values)``: the few features that are non-zero and
their values. Working with those sparse indices instead of a long vector of
zeros is what makes the learners fast.
"""

from __future__ import annotations

import numpy as np

from crawlerlib._validate import check_int, check_number

#: Full tile grids larger than this need hashing (``size=...``): their weights would not fit.
MAX_FEATURES = 10_000_000

# Odd multipliers for the deterministic hash (Python's hash() changes between runs).
_HASH_PRIMES = np.array([0x9E3779B1, 0x85EBCA77, 0xC2B2AE3D, 0x27D4EB2F, 0x165667B1,
                         0xD3A2646C, 0xFD7046C5, 0xB55A4F09], dtype=np.uint64)


def _bounds(low, high) -> tuple[np.ndarray, np.ndarray]:
    """``low`` and ``high`` as float vectors of one length, finite, with low < high."""
    low = np.atleast_1d(np.asarray(low, dtype=float))
    high = np.atleast_1d(np.asarray(high, dtype=float))
    if low.ndim != 1 or low.shape != high.shape or low.size == 0:
        raise ValueError(f"low and high must be lists of the same length, got {low.tolist()} "
                         f"and {high.tolist()}")
    if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))):
        raise ValueError(f"low and high must be finite numbers (pick a range for velocities), "
                         f"got {low.tolist()} and {high.tolist()}")
    if np.any(low >= high):
        raise ValueError(f"every low must be smaller than its high, got {low.tolist()} "
                         f"and {high.tolist()}")
    return low, high


def _per_dim(name: str, value, dims: int, low: int) -> np.ndarray:
    """An int (same for every state variable) or one int per variable."""
    values = np.asarray(value, dtype=object).ravel().tolist()
    if len(values) == 1:
        values = values * dims
    if len(values) != dims:
        raise ValueError(f"{name} must be a whole number or a list of {dims}, got {value!r}")
    return np.array([check_int(name, v, low) for v in values], dtype=np.int64)


class FeatureMap:
    """Base class: subclasses set ``dims``, ``n_features`` and implement :meth:`active`."""

    dims: int
    n_features: int
    #: The sum of the feature values of every state, if it is the same for all states
    #: (``tilings`` for tile coding, 1 for normalized RBFs); ``None`` otherwise.
    activation_sum: float | None = None

    def active(self, states) -> tuple[np.ndarray, np.ndarray]:
        """The non-zero features of one state ``(dims,)`` or of many ``(N, dims)``.

        Returns:
            ``(indices, values)``, each of shape ``(k,)`` for one state or
            ``(N, k)`` for many.
        """
        raise NotImplementedError

    def transform(self, states) -> np.ndarray:
        """The full feature vector: shape ``(n_features,)`` or ``(N, n_features)``."""
        indices, values = self.active(states)
        single = indices.ndim == 1
        indices, values = np.atleast_2d(indices), np.atleast_2d(values)
        dense = np.zeros((indices.shape[0], self.n_features))
        rows = np.repeat(np.arange(indices.shape[0]), indices.shape[1])
        np.add.at(dense, (rows, indices.ravel()), values.ravel())  # hashed tiles may collide
        return dense[0] if single else dense

    def __call__(self, states) -> np.ndarray:
        return self.transform(states)

    def _states(self, states) -> np.ndarray:
        """``states`` as a float array of shape ``(dims,)`` or ``(N, dims)``."""
        x = np.asarray(states, dtype=float)
        if x.ndim not in (1, 2) or x.shape[-1] != self.dims:
            raise ValueError(f"a state must have {self.dims} numbers (or be an array of such "
                             f"states), got shape {x.shape}")
        if not np.isfinite(x).all():  # NaN would fall in no tile and give garbage indices
            bad = x if x.ndim == 1 else x[~np.isfinite(x).all(axis=1)][0]
            raise ValueError(f"a state must be finite numbers, got {bad.tolist()} (a NaN or an "
                             f"infinity usually means the simulation blew up: check its step sizes)")
        return x


class TileCoder(FeatureMap):
    """CMAC tile coding: ``tilings`` offset grids of ``tiles`` tiles per state variable.

    Introduced in lesson 07 (Sutton & Barto, 2nd ed., §9.5.4). The range
    ``[low, high]`` of every state variable is cut into ``tiles`` tiles. Each
    tiling is shifted by a fraction of a tile, a different fraction in each
    variable (the asymmetric offsets 1, 3, 5, … recommended by Miller and
    Glanz), so the tilings need ``tiles + 1`` tiles per variable to cover the
    range. Every state switches on exactly one tile per tiling, so
    ``tilings`` features are 1 and all others 0. States outside the range are
    treated as the nearest state on its border.

    With many state variables the number of tiles explodes; ``size=`` then
    hashes the tiles into a table of that many features (distant tiles may
    share a weight, which costs little when ``size`` is generous).

    Args:
        low: the smallest value of each state variable, e.g. ``[-1.2, -0.07]``.
        high: the largest value of each state variable, e.g. ``[0.5, 0.07]``.
        tilings: the number of offset grids (≥ 1; a power of two at least
            4 × the number of variables spreads the offsets best).
        tiles: tiles per variable across the range: one number for all, or one
            per variable (≥ 1).
        size: hash into this many features when the full tile grid is larger
            (``None``: no hashing; the grid must then have at most 10 million tiles).

    Example:
        >>> coder = TileCoder([-1.2, -0.07], [0.5, 0.07], tilings=8, tiles=8)
        >>> coder.n_features
        648
        >>> indices, values = coder.active([-0.5, 0.0])   # 8 tiles, each with value 1
    """

    def __init__(self, low, high, tilings: int = 8, tiles=8, *, size: int | None = None) -> None:
        self.low, self.high = _bounds(low, high)
        self.dims = self.low.size
        self.tilings = check_int("tilings", tilings, 1, 4096)
        self.tiles = _per_dim("tiles", tiles, self.dims, 1)
        self.tile_width = (self.high - self.low) / self.tiles
        self._per_width = 1.0 / self.tile_width
        shape = self.tiles + 1  # one extra tile per variable because of the offsets
        self.tiles_per_tiling = int(np.prod(shape.astype(float)))
        full = self.tilings * self.tiles_per_tiling
        if size is not None:
            size = check_int("size", size, 1, MAX_FEATURES)
        elif full > MAX_FEATURES:
            raise ValueError(f"{self.tilings} tilings of {' × '.join(map(str, shape))} tiles "
                             f"make {full:.3g} features, too many to store: pass size=... "
                             f"(e.g. size=2**20) to hash them into fewer")
        self.hashed = size is not None and full > size
        self.n_features = size if size is not None else full
        self.activation_sum = float(self.tilings)
        # Tiling t is shifted by (t * (2d + 1) / tilings) mod 1 tiles in variable d.
        odd = 2 * np.arange(self.dims) + 1
        self.offsets = (np.arange(self.tilings)[:, None] * odd % self.tilings) / self.tilings
        self._strides = np.cumprod(np.concatenate([[1], shape[:0:-1]]))[::-1].astype(np.int64)
        self._tiling_start = np.arange(self.tilings, dtype=np.int64) * self.tiles_per_tiling
        self._ones = np.ones(self.tilings)

    def coordinates(self, states) -> np.ndarray:
        """Which tile of each tiling a state falls in, per variable: ``(tilings, dims)`` ints
        (``(N, tilings, dims)`` for many states), each between 0 and ``tiles``."""
        x = self._states(states)
        # np.minimum/np.maximum: np.clip has more overhead on a single state.
        scaled = (np.minimum(np.maximum(x, self.low), self.high) - self.low) * self._per_width
        # The shifted positions are never negative, so int() rounds them down, like floor.
        return (scaled[..., None, :] + self.offsets).astype(np.int64)

    def active(self, states) -> tuple[np.ndarray, np.ndarray]:
        """The ``tilings`` active tile numbers of a state (value 1 each); see :class:`FeatureMap`."""
        coords = self.coordinates(states)
        if self.hashed:
            indices = self._hash(coords)
        else:
            indices = coords.dot(self._strides) + self._tiling_start
        values = self._ones if indices.ndim == 1 else np.ones(indices.shape)
        return indices, values

    def _hash(self, coords: np.ndarray) -> np.ndarray:
        """Mix (tiling, coordinates) into a number below ``n_features``, the same on every run."""
        tiling = np.arange(self.tilings, dtype=np.uint64)
        h = (tiling + np.uint64(1)) * _HASH_PRIMES[0]
        for d in range(self.dims):
            h = (h ^ (coords[..., d].astype(np.uint64) * _HASH_PRIMES[1 + d % 7])) \
                * _HASH_PRIMES[0]
            h ^= h >> np.uint64(29)
        return (h % np.uint64(self.n_features)).astype(np.int64)

    # --- for drawing the tilings ------------------------------------------------------------

    def edges(self, tiling: int, dim: int) -> np.ndarray:
        """Where the tiles of one tiling begin and end along one variable (inside the range).

        The first value is ``low[dim]`` and the last ``high[dim]``; in between are the
        tile borders. Use it to draw a tiling as a grid.
        """
        tiling = check_int("tiling", tiling, 0, self.tilings - 1)
        dim = check_int("dim", dim, 0, self.dims - 1)
        borders = (np.arange(self.tiles[dim] + 2) - self.offsets[tiling, dim]) \
            * self.tile_width[dim] + self.low[dim]
        inside = borders[(borders > self.low[dim]) & (borders < self.high[dim])]
        return np.concatenate([[self.low[dim]], inside, [self.high[dim]]])

    def tile_box(self, state, tiling: int) -> tuple[np.ndarray, np.ndarray]:
        """The corners ``(lower, upper)`` of the tile of ``tiling`` that ``state`` switches on,
        clipped to the range (to highlight it in a drawing)."""
        tiling = check_int("tiling", tiling, 0, self.tilings - 1)
        coords = self.coordinates(state)
        if coords.ndim != 2:
            raise ValueError("tile_box takes one state, not several")
        start = (coords[tiling] - self.offsets[tiling]) * self.tile_width + self.low
        lower = np.clip(start, self.low, self.high)
        upper = np.clip(start + self.tile_width, self.low, self.high)
        return lower, upper

    def __repr__(self) -> str:
        tiles = self.tiles.tolist() if len(set(self.tiles.tolist())) > 1 else int(self.tiles[0])
        hashed = f", size={self.n_features}" if self.hashed else ""
        return f"TileCoder(tilings={self.tilings}, tiles={tiles}{hashed})"


class RBFFeatures(FeatureMap):
    """Radial basis functions: one Gaussian bump per centre.

    Introduced in lesson 07 (Sutton & Barto, 2nd ed., §9.5.5). Feature ``i`` of a
    state ``s`` is ``exp(-½ Σ_d ((s_d − c_id) / σ_id)²)``; with
    ``normalized=True`` the features of a state are divided by their sum, so
    they add up to 1 (a "normalized RBF network": the value is a weighted
    average of the weights of the nearby centres, which also keeps values
    sensible far from every centre).

    Args:
        centres: the centres, shape ``(n, dims)`` (a list of states).
        widths: the σ of the bumps: one number, one per variable ``(dims,)``, or one
            per centre and variable ``(n, dims)``; all > 0.
        normalized: divide by the sum of the features.

    Example:
        >>> rbf = RBFFeatures.grid([-1.2, -0.07], [0.5, 0.07], points=9)
        >>> rbf.n_features
        81
    """

    def __init__(self, centres, widths, normalized: bool = True) -> None:
        centres = np.asarray(centres, dtype=float)
        if centres.ndim == 1:
            centres = centres[:, None]
        if centres.ndim != 2 or centres.size == 0 or not np.all(np.isfinite(centres)):
            raise ValueError(f"centres must be a list of states (shape (n, dims)) of finite "
                             f"numbers, got shape {centres.shape}")
        self.centres = centres
        self.n_features, self.dims = centres.shape
        widths = np.asarray(widths, dtype=float)
        try:
            self.widths = np.broadcast_to(widths, centres.shape).copy()
        except ValueError:
            raise ValueError(f"widths must be one number, {self.dims} numbers or an array of "
                             f"shape {centres.shape}, got shape {widths.shape}") from None
        if not np.all(np.isfinite(self.widths)) or np.any(self.widths <= 0):
            raise ValueError(f"widths must be greater than 0, got {widths.tolist()}")
        if not isinstance(normalized, (bool, np.bool_)):
            raise ValueError(f"normalized must be True or False, got {normalized!r}")
        self.normalized = bool(normalized)
        self.activation_sum = 1.0 if self.normalized else None
        self._all = np.arange(self.n_features)

    @classmethod
    def grid(cls, low, high, points=5, widths=None, normalized: bool = True) -> RBFFeatures:
        """Centres on a regular grid over ``[low, high]``, ``points`` per variable.

        Args:
            low, high: the range of each state variable.
            points: centres per variable: one number for all or one per variable (≥ 2).
            widths: σ per variable; default: the distance between two centres.
            normalized: see :class:`RBFFeatures`.
        """
        low, high = _bounds(low, high)
        points = _per_dim("points", points, low.size, 2)
        axes = [np.linspace(lo, hi, n) for lo, hi, n in zip(low, high, points)]
        centres = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, low.size)
        if widths is None:
            widths = (high - low) / (points - 1)
        return cls(centres, widths, normalized)

    def active(self, states) -> tuple[np.ndarray, np.ndarray]:
        """Every feature is active (a bump never reaches 0); see :class:`FeatureMap`."""
        x = self._states(states)
        single = x.ndim == 1
        x = np.atleast_2d(x)
        z = (x[:, None, :] - self.centres) / self.widths
        exponent = -0.5 * np.einsum("nkd,nkd->nk", z, z)
        if self.normalized:
            # Shifting by the largest exponent changes nothing after normalizing, but it
            # keeps a state far from every centre from dividing 0 by 0.
            values = np.exp(exponent - exponent.max(axis=1, keepdims=True))
            values /= values.sum(axis=1, keepdims=True)
        else:
            values = np.exp(exponent)
        if single:
            return self._all, values[0]
        return np.broadcast_to(self._all, values.shape), values

    def __repr__(self) -> str:
        return f"RBFFeatures({self.n_features} centres, normalized={self.normalized})"


def check_feature_map(features) -> FeatureMap:
    """Raise a clear error unless ``features`` looks like a feature map."""
    for attribute in ("n_features", "dims", "active"):
        if not hasattr(features, attribute):
            raise ValueError(f"features must be a feature map such as TileCoder or RBFFeatures "
                             f"(with {attribute!r}), got {features!r}")
    check_number("features.n_features", features.n_features, 1)
    return features
