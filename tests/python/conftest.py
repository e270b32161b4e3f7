from __future__ import annotations

import os
from pathlib import Path

import pytest

import advplan

REPO = Path(__file__).resolve().parents[2]

# tools/test-sanitize.sh sets this: the tests must then run against the sanitized build, never
# silently against the regular one.
if os.environ.get("ADVPLAN_EXPECT_SANITIZED") and "sanitize" not in advplan._core.__file__:
    raise RuntimeError(f"ADVPLAN_EXPECT_SANITIZED is set but advplan._core was loaded from {advplan._core.__file__}")


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """../shared/data beside the repository (override: ADVPLAN_SHARED_DATA)."""
    path = Path(os.environ.get("ADVPLAN_SHARED_DATA", REPO.parent / "shared" / "data"))
    if not (path / "robots").is_dir():
        pytest.fail(f"shared data not found at {path}; set ADVPLAN_SHARED_DATA")
    return path


@pytest.fixture(scope="session")
def arm() -> advplan.RobotModel:
    return advplan.human_arm()


@pytest.fixture(scope="session")
def panda(shared_data: Path) -> advplan.RobotModel:
    return advplan.panda(shared_data / "robots" / "panda")


@pytest.fixture(scope="session")
def iiwa(shared_data: Path) -> advplan.RobotModel:
    return advplan.kuka_iiwa(shared_data / "robots" / "kuka_iiwa")
