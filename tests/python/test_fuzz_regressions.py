"""Every input that once crashed a fuzz target (tests/fuzz/regressions/<target>/) is replayed through
the regular build: the reader must load it or refuse it with its own clear error, nothing else."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

import advplan
from advplan import mocap

REGRESSIONS = Path(__file__).resolve().parents[1] / "fuzz" / "regressions"
CASES = sorted((p.parent.name, p) for p in REGRESSIONS.glob("*/*") if p.is_file())


@pytest.mark.parametrize("target,path", CASES, ids=[f"{t}/{p.name[:18]}" for t, p in CASES])
def test_regression_input_is_read_or_refused_cleanly(target: str, path: Path, tmp_path: Path, shared_data: Path) -> None:
    copy = tmp_path / f"input.{target}"
    shutil.copyfile(path, copy)
    try:
        if target == "bvh":
            mocap.read_bvh(copy).positions()
        elif target == "asf":
            mocap.read_asf(copy)
        elif target == "amc":
            skeleton = mocap.read_asf(shared_data / "cmu-mocap" / "asf-amc" / "09" / "09.asf")
            mocap.amc_positions(skeleton, mocap.read_amc(copy, skeleton), ["rhumerus"])
        elif target == "urdf":
            advplan.RobotModel.from_urdf_file(str(copy))
        elif target == "srdf":
            advplan.RobotModel.from_urdf_file(str(advplan.data_dir() / "robots" / "human_arm" / "human_arm.urdf"),
                                              srdf=str(copy))
        elif target == "safetensors":
            advplan.DiscriminatorNetwork.load(str(copy))
        else:
            pytest.fail(f"unknown fuzz target folder {target!r}")
    except (mocap.MocapError, advplan.Error, ValueError):
        pass  # a clean refusal (MocapError is a ValueError; std::invalid_argument arrives as one)


def test_every_python_reader_has_kept_its_crash_inputs() -> None:
    for target in ("bvh", "asf", "amc"):
        assert any((REGRESSIONS / target).iterdir()), target
