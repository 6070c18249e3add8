"""The crawler's physics: kinematics on hand-computed poses, contact, and the stroke integral."""

import math
from dataclasses import replace

import numpy as np
import pytest

from crawlerlib.worlds.crawler_physics import (
    GRASS,
    ISOTROPIC_TAR,
    TAR,
    CrawlerGeometry,
    Surface,
    arm_points,
    claw_lean,
    contact_map,
    displacement_table,
    joint_angles,
    joint_path,
    poses_along,
    rotate,
    settle,
    tip_offset,
    to_ticks,
)

UP, DOWN, LEFT, RIGHT = range(4)
GEOMETRY = CrawlerGeometry()
#: The same robot with a round tip that always holds: the no-slip, reversible physics.
ROUND_TIP = replace(GEOMETRY, claw=0.0, hold_reach=math.inf)
FIRM = Surface("firm")  # grip 1 both ways


def test_arm_straight_out_then_forearm_down():
    g = CrawlerGeometry(shoulder=(18.0, 4.0), upper_arm=10.0, forearm=8.0)
    elbow, tip = arm_points(g, 0.0, -90.0)
    assert elbow == pytest.approx([28.0, 4.0])
    assert tip == pytest.approx([28.0, -4.0])


def test_arm_straight_up_then_forearm_forward():
    g = CrawlerGeometry(shoulder=(18.0, 4.0), upper_arm=10.0, forearm=8.0)
    elbow, tip = arm_points(g, 90.0, -90.0)
    assert elbow == pytest.approx([18.0, 14.0])
    assert tip == pytest.approx([26.0, 14.0])


def test_pitch_puts_the_tip_on_the_ground():
    # Tip 10 ahead of and 10 below the rear axle, axle 5 above the ground:
    # 5 + 10 sin p - 10 cos p = 0  =>  p = 45° - asin(5 / (10 √2)) = 24.295°.
    g = CrawlerGeometry(wheel_radius=5.0)
    pitch, contact = settle(g, np.array([10.0, -10.0]))
    assert contact
    assert np.degrees(pitch) == pytest.approx(45.0 - np.degrees(np.arcsin(5 / (10 * np.sqrt(2)))))
    assert np.degrees(pitch) == pytest.approx(24.295, abs=1e-3)
    assert 5.0 + rotate(np.array([10.0, -10.0]), pitch)[1] == pytest.approx(0.0, abs=1e-12)


def test_tip_above_the_ground_leaves_the_body_level():
    g = CrawlerGeometry(wheel_radius=5.0)
    pitch, contact = settle(g, np.array([10.0, -4.0]))
    assert not contact and pitch == 0.0


def test_joints_move_linearly_in_joint_angle():
    path = joint_path(np.array([40.0, -20.0]), np.array([22.5, -40.0]), 4)
    assert path.shape == (5, 2)
    assert path[2] == pytest.approx([31.25, -30.0])
    assert np.diff(path, axis=0) == pytest.approx(np.tile([-4.375, -5.0], (4, 1)))


def test_joint_angles_span_the_ranges():
    shoulder, elbow = joint_angles(GEOMETRY, 5, 5)
    assert shoulder[0] == GEOMETRY.shoulder_range[0] and shoulder[-1] == GEOMETRY.shoulder_range[1]
    assert elbow[0] == GEOMETRY.elbow_range[0] and elbow[-1] == GEOMETRY.elbow_range[1]


def test_a_stroke_in_the_air_moves_nothing():
    shoulder, elbow = joint_angles(GEOMETRY, 5, 5)
    path = joint_path(np.array([shoulder[0], elbow[0]]), np.array([shoulder[0], elbow[-1]]), 20)
    poses = poses_along(GEOMETRY, path)
    assert not any(p.contact for p in poses)
    assert all(p.body_x == 0.0 for p in poses)
    table = displacement_table(GEOMETRY, 5, 5)
    assert np.all(table[0] == 0.0)


def test_a_planted_tip_that_holds_does_not_slip():
    shoulder, elbow = joint_angles(GEOMETRY, 5, 5)
    path = joint_path(np.array([shoulder[4], elbow[1]]), np.array([shoulder[4], elbow[2]]), 20)
    poses = poses_along(ROUND_TIP, path, body_x=5.0, surface=FIRM)
    assert all(p.contact for p in poses)
    tips = np.array([p.tip for p in poses])
    assert tips[:, 0] == pytest.approx(np.full(len(poses), tips[0, 0]))
    assert tips[:, 1] == pytest.approx(np.zeros(len(poses)), abs=1e-9)
    assert poses[-1].body_x > poses[0].body_x == 5.0  # pulling the tip back moves the body on


def test_grip_is_the_fraction_of_the_stroke_that_moves_the_body():
    half = Surface("test", grip=0.5)
    assert displacement_table(ROUND_TIP, 5, 5, half) == pytest.approx(
        0.5 * displacement_table(ROUND_TIP, 5, 5, FIRM))


def test_a_tip_beyond_its_holding_reach_slides_and_the_body_stands():
    # Coulomb: the farther ahead the tip, the less weight it carries, the sooner it slides.
    free = displacement_table(ROUND_TIP, 5, 5, FIRM)
    near = displacement_table(replace(ROUND_TIP, hold_reach=1.0), 5, 5, FIRM)
    assert np.abs(free).max() > 1.0 and near == pytest.approx(0.0)  # every tip is > 1.5 cm ahead


def test_back_grip_lets_backward_pulls_slide_sooner():
    geometry = replace(ROUND_TIP, hold_reach=GEOMETRY.hold_reach)
    free = displacement_table(geometry, 5, 5, FIRM)
    for back_grip in (0.0, 0.5):
        claw = displacement_table(geometry, 5, 5, Surface("test", back_grip=back_grip))
        assert claw[free > 0] == pytest.approx(free[free > 0])  # forward pushes hold as before
        assert np.all(claw[free < 0] >= free[free < 0] - 1e-12)  # backward pulls lose motion
    nothing_back = displacement_table(geometry, 5, 5, Surface("test", back_grip=0.0))
    assert nothing_back[free < 0] == pytest.approx(0.0)
    # With an unlimited reach every tip holds: back_grip changes nothing.
    assert displacement_table(ROUND_TIP, 5, 5, Surface("test", back_grip=0.3)) == pytest.approx(free)


def test_the_claw_leans_with_the_forearm():
    g = replace(GEOMETRY, claw_angle=0.0, claw_width=90.0)
    # The forearm straight down: the claw (along it) points down, no lean.
    assert claw_lean(g, -90.0, 0.0, 0.0) == pytest.approx(0.0)
    assert claw_lean(g, -45.0, 0.0, 0.0) == pytest.approx(0.5)  # 45° forward of straight down
    assert claw_lean(g, -135.0, 0.0, 0.0) == pytest.approx(-0.5)  # 45° behind it
    assert claw_lean(g, -90.0, 0.0, np.radians(45.0)) == pytest.approx(0.5)  # the body pitched up
    assert claw_lean(replace(g, claw_width=10.0), -45.0, 0.0, 0.0) == 1.0  # clipped


def test_a_claw_pointing_forward_skids_when_it_pushes_the_body_forward():
    # A claw digs in when dragged against its point and skids when dragged along it.
    shoulder, elbow = joint_angles(GEOMETRY, 5, 5)
    path = joint_path(np.array([shoulder[4], elbow[0]]), np.array([shoulder[4], elbow[1]]), 20)
    _, pitch, contact, _ = tip_offset(ROUND_TIP, path[:, 0], path[:, 1])
    forearm = path[:, 0] + path[:, 1] + np.degrees(pitch)
    plain = replace(ROUND_TIP, hold_reach=60.0)
    free = poses_along(plain, path, surface=FIRM)[-1].body_x
    assert contact.all() and free > 0  # A4 → B4 pushes the body forward
    moved = {}
    for points, from_down in (("forward", 45.0), ("backward", -45.0)):
        angle = -90.0 + from_down - forearm.mean()
        g = replace(plain, claw=1.0, claw_angle=(angle + 180.0) % 360.0 - 180.0, claw_width=10.0)
        assert np.all(claw_lean(g, path[:, 0], path[:, 1], pitch) == np.sign(from_down))
        moved[points] = poses_along(g, path, surface=FIRM)[-1].body_x
    assert moved["forward"] == pytest.approx(0.0, abs=1e-12)
    assert moved["backward"] == pytest.approx(free)


def test_surfaces_are_validated():
    with pytest.raises(ValueError, match="back_grip must be between 0 and 1, got 1.5"):
        Surface("test", back_grip=1.5)
    with pytest.raises(ValueError, match="sink must be at least 0"):
        Surface("test", sink=-1.0)


def test_grass_tip_sinks_in_so_fewer_cells_touch():
    tar, grass = contact_map(GEOMETRY, 5, 5, TAR), contact_map(GEOMETRY, 5, 5, GRASS)
    assert np.all(tar >= grass) and tar.sum() > grass.sum()


def test_pose_keeps_the_robot_in_one_piece():
    shoulder, elbow = joint_angles(GEOMETRY, 5, 5)
    for row, col in [(0, 0), (3, 2), (4, 4)]:
        (p,) = poses_along(GEOMETRY, np.array([[shoulder[row], elbow[col]]]), body_x=2.0)
        pts = {k: np.array(getattr(p, k)) for k in ("rear_wheel", "front_wheel", "shoulder",
                                                   "elbow", "tip")}
        assert p.rear_wheel == pytest.approx((2.0, GEOMETRY.wheel_radius))
        assert np.linalg.norm(pts["front_wheel"] - pts["rear_wheel"]) == pytest.approx(
            GEOMETRY.wheelbase)
        assert np.linalg.norm(pts["shoulder"] - pts["elbow"]) == pytest.approx(GEOMETRY.upper_arm)
        assert np.linalg.norm(pts["elbow"] - pts["tip"]) == pytest.approx(GEOMETRY.forearm)
        assert p.tip[1] >= -1e-9  # never below the tar
        assert (p.body_pitch > 0) == p.contact
        assert p.front_wheel[1] >= GEOMETRY.wheel_radius - 1e-9  # lifted, never sunk


REVERSE = {UP: DOWN, DOWN: UP, LEFT: RIGHT, RIGHT: LEFT}
STEP = {UP: (-1, 0), DOWN: (1, 0), LEFT: (0, -1), RIGHT: (0, 1)}


def wiggles(table):
    """Net displacement of every move followed by its reverse."""
    rows, cols = table.shape[:2]
    return np.array([table[r, c, a] + table[r + dr, c + dc, REVERSE[a]]
                     for r in range(rows) for c in range(cols) for a, (dr, dc) in STEP.items()
                     if 0 <= r + dr < rows and 0 <= c + dc < cols])


def test_reversing_a_move_undoes_it_when_the_tip_always_holds():
    # Quasi-static and no slip either way: the reverse path returns the body exactly.
    assert wiggles(displacement_table(ROUND_TIP, 5, 5, ISOTROPIC_TAR)) == pytest.approx(0.0, abs=1e-12)


def test_on_tar_a_planted_wiggle_creeps_forward_and_never_back():
    # Like the recorded robot (A3↓ +19 but A4↑ only −8): far tips slide on the way back.
    net = wiggles(displacement_table(GEOMETRY, 5, 5, TAR))
    assert np.all(net >= -1e-12) and net.max() > 0.5


def test_reversing_the_forearm_swing_mirrors_the_table_left_to_right():
    g = GEOMETRY
    mirrored = replace(g, elbow_range=g.elbow_range[::-1])
    table, other = displacement_table(g, 5, 5), displacement_table(mirrored, 5, 5)
    assert other == pytest.approx(table[:, ::-1][:, :, [UP, DOWN, RIGHT, LEFT]])


def test_reversing_the_arm_lift_mirrors_the_table_top_to_bottom():
    g = GEOMETRY
    mirrored = replace(g, shoulder_range=g.shoulder_range[::-1])
    table, other = displacement_table(g, 5, 5), displacement_table(mirrored, 5, 5)
    assert other == pytest.approx(table[::-1][:, :, [DOWN, UP, LEFT, RIGHT]])


def test_sub_steps_converge():
    fine = displacement_table(replace(GEOMETRY, substeps=2000), 5, 5)
    assert np.abs(displacement_table(GEOMETRY, 5, 5) - fine).max() < 0.01  # cm, a tenth of a tick
    assert np.array_equal(to_ticks(displacement_table(GEOMETRY, 5, 5), GEOMETRY),
                          to_ticks(fine, GEOMETRY))


def test_ticks_are_rounded_displacements():
    millimetre = replace(GEOMETRY, tick_length=0.1)
    assert to_ticks(np.array([0.14, 0.16, -0.16, 2.0]), millimetre).tolist() == [1, 2, -2, 20]


@pytest.mark.parametrize("field, value, message", [
    ("forearm", -1.0, "forearm must be greater than 0, got -1.0"),
    ("substeps", 0, "substeps must be between 1 and 10000, got 0"),
    ("shoulder_range", (40.0, 200.0), "shoulder_range must be between -180 and 180, got 200.0"),
    ("elbow_range", 5.0, "elbow_range must be a pair of numbers"),
    ("claw", 1.5, "claw must be between 0 and 1, got 1.5"),
    ("claw_angle", 200.0, "claw_angle must be between -180 and 180, got 200.0"),
    ("claw_width", 0.0, "claw_width must be in (0, 180], got 0.0"),
    ("hold_reach", -1.0, "hold_reach must be greater than 0, got -1.0"),
])
def test_geometry_is_validated(field, value, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        CrawlerGeometry(**{field: value})


def test_geometry_accepts_lists_and_stays_hashable():
    g = CrawlerGeometry(shoulder=list(GEOMETRY.shoulder))
    assert g.shoulder == GEOMETRY.shoulder and hash(g) == hash(CrawlerGeometry())
