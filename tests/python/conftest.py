from __future__ import annotations

import os
from pathlib import Path

import pytest

import advplan

REPO = Path(__file__).resolve().parents[2]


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
