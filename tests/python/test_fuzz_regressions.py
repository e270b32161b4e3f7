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


def test_a_fuzz_campaign_continues_only_on_the_same_code_and_corpus(tmp_path: Path) -> None:
    """make fuzz counts a target's executions over runs (tests/fuzz/run.py) only while the code it
    tests is the one the last run tested and the inputs that run found are still there."""
    from conftest import fuzz_runner

    fuzz_run = fuzz_runner()
    row = {"digest": "abc", "executions": 400, "seconds": 10.0, "date": "2026-12-20T06:00:00+00:00"}
    work = tmp_path / "work"
    assert fuzz_run.campaign_so_far(row, "abc", work) is None  # no corpus
    work.mkdir()
    assert fuzz_run.campaign_so_far(row, "abc", work) is None  # an empty one
    (work / "input").write_bytes(b"x")
    assert fuzz_run.campaign_so_far(row, "abc", work) == {"executions": 400, "seconds": 10.0, "runs": 1,
                                                          "since": "2026-12-20T06:00:00+00:00"}
    assert fuzz_run.campaign_so_far(row, "abd", work) is None  # other code
    assert fuzz_run.campaign_so_far({}, "abc", work) is None  # no run recorded
    later = {**row, "campaign": {"executions": 900, "seconds": 30.0, "runs": 2, "since": "2026-12-19T00:00:00+00:00"}}
    assert fuzz_run.campaign_so_far(later, "abc", work) == later["campaign"]
    # The digest is of the bytes tested: another reader's text is another campaign.
    assert fuzz_run.code_digest("bvh") == fuzz_run.code_digest("asf") != ""
