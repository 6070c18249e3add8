"""Every test starts with no wrong tries counted, so a check's hints do not depend on test order."""

import pytest

from crawlerlib.lessons import verdicts


@pytest.fixture(autouse=True)
def fresh_tries():
    verdicts.forget_tries()
    yield
    verdicts.forget_tries()
