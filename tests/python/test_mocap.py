"""Motion capture readers: AMC and BVH of the same trials agree; bad files name file and line."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from advplan import mocap

BVH_ARM = {"r": ["RightArm", "RightForeArm", "RightHand"], "l": ["LeftArm", "LeftForeArm", "LeftHand"]}
AMC_ARM = {"r": ["rhumerus", "rradius", "rwrist"], "l": ["lhumerus", "lradius", "lwrist"]}


@pytest.mark.parametrize("subject,trial", [("09", "09_12"), ("07", "07_05")])
def test_amc_and_bvh_of_the_same_trial_agree(shared_data: Path, subject: str, trial: str) -> None:
    root = shared_data / "cmu-mocap"
    bvh = mocap.read_bvh(root / "bvh" / subject / f"{trial}.bvh")
    skeleton = mocap.read_asf(root / "asf-amc" / subject / f"{subject}.asf")
    amc = mocap.read_amc(root / "asf-amc" / subject / f"{trial}.amc", skeleton)
    assert bvh.frame_time == pytest.approx(1 / 120, rel=1e-4)
    for side in "rl":
        b = bvh.positions(BVH_ARM[side])  # the added T-pose frame is skipped
        a = mocap.amc_positions(skeleton, amc, AMC_ARM[side])
        assert a.shape == b.shape and len(a) == len(amc.frames["root"])
        # Shoulder → elbow and elbow → end of the radius; the whole arm is offset by the thorax
        # length the BVH conversion lost, so compare vectors, not positions.
        np.testing.assert_allclose(np.diff(b, axis=1), np.diff(a, axis=1), atol=1e-5)
        upper_arm = np.linalg.norm(b[:, 1] - b[:, 0], axis=1)
        np.testing.assert_allclose(upper_arm, skeleton.bones[f"{side}humerus"].length * skeleton.unit_m, rtol=1e-5)


TINY_BVH = """HIERARCHY
ROOT Hips
{{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
  JOINT Arm
  {{
    OFFSET 0 0 0
    CHANNELS 3 Zrotation Yrotation Xrotation
    JOINT ForeArm
    {{
      OFFSET 10 0 0
      CHANNELS 3 Zrotation Yrotation Xrotation
      End Site
      {{
        OFFSET 5 0 0
      }}
    }}
  }}
}}
MOTION
Frames: {frames}
Frame Time: 0.0083333
{rows}"""


def write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_tiny_bvh_gives_known_positions(tmp_path: Path) -> None:
    rows = "0 0 0 0 0 0 0 0 0 0 0 0\n1 2 3 0 0 0 90 0 0 0 0 0"
    motion = mocap.read_bvh(write(tmp_path, "tiny.bvh", TINY_BVH.format(frames=2, rows=rows)))
    positions = motion.positions(["Hips", "Arm", "ForeArm"], skip_tpose=False) / motion.unit_m
    np.testing.assert_allclose(positions[0], [[0, 0, 0], [0, 0, 0], [10, 0, 0]], atol=1e-12)
    # Frame 1: root moved to (1, 2, 3); the arm turned 90° about z, so the forearm points along +y.
    np.testing.assert_allclose(positions[1], [[1, 2, 3], [1, 2, 3], [1, 12, 3]], atol=1e-12)


def test_bad_bvh_files_name_file_and_line(tmp_path: Path) -> None:
    good_rows = "0 0 0 0 0 0 0 0 0 0 0 0"
    cases = {
        "truncated.bvh": (TINY_BVH.format(frames=3, rows=good_rows), r"truncated\.bvh:\d+: 'Frames: 3' but the file holds 1"),
        "count.bvh": (TINY_BVH.format(frames=1, rows="0 0 0"), r"count\.bvh:24: frame has 3 values, the hierarchy has 12"),
        "nan.bvh": (TINY_BVH.format(frames=1, rows=good_rows.replace("0 0 0 0", "nan 0 0 0", 1)), r"nan\.bvh:24: NaN"),
        "word.bvh": (TINY_BVH.format(frames=1, rows=good_rows.replace("0", "x", 1)), r"word\.bvh:24: not a number"),
        "nomotion.bvh": (TINY_BVH.format(frames=1, rows="").split("MOTION")[0], r"nomotion\.bvh:\d+: no MOTION section"),
        "channels.bvh": (TINY_BVH.format(frames=1, rows=good_rows).replace("CHANNELS 3 Zrotation Yrotation Xrotation",
                                                                          "CHANNELS 3 Zrotation Wrotation Xrotation", 1),
                         r"channels\.bvh:9: CHANNELS"),
        "header.bvh": ("HIERARCHIE\n", r"header\.bvh:1: expected 'HIERARCHY'"),
    }
    for name, (text, pattern) in cases.items():
        with pytest.raises(mocap.MocapError, match=pattern):
            mocap.read_bvh(write(tmp_path, name, text))
    with pytest.raises(FileNotFoundError):
        mocap.read_bvh(tmp_path / "absent.bvh")


def test_bad_amc_files_name_file_and_line(shared_data: Path, tmp_path: Path) -> None:
    skeleton = mocap.read_asf(shared_data / "cmu-mocap" / "asf-amc" / "09" / "09.asf")
    header = ":FULLY-SPECIFIED\n:DEGREES\n"
    frame = "1\nroot 0 0 0 0 0 0\nrhumerus 1 2 3\n"
    with pytest.raises(mocap.MocapError, match=r"unknown\.amc:6: unknown bone 'rtail'"):
        mocap.read_amc(write(tmp_path, "unknown.amc", header + frame + "rtail 1\n"), skeleton)
    with pytest.raises(mocap.MocapError, match=r"values\.amc:5: bone 'rhumerus' has 2 values, its dof needs 3"):
        mocap.read_amc(write(tmp_path, "values.amc", header + "1\nroot 0 0 0 0 0 0\nrhumerus 1 2\n"), skeleton)
    with pytest.raises(mocap.MocapError, match=r"truncated\.amc:\d+: bone 'rhumerus' appears in 1 of 2 frames"):
        mocap.read_amc(write(tmp_path, "truncated.amc", header + frame + "2\nroot 0 0 0 0 0 0\n"), skeleton)
    with pytest.raises(mocap.MocapError, match=r"nan\.amc:5: bone 'rhumerus': NaN"):
        mocap.read_amc(write(tmp_path, "nan.amc", header + "1\nroot 0 0 0 0 0 0\nrhumerus 1 nan 3\n"), skeleton)
    with pytest.raises(mocap.MocapError, match=r"bad\.asf:3: malformed :bonedata entry"):
        mocap.read_asf(write(tmp_path, "bad.asf", ":bonedata\nbegin\nlength x\nend\n"))
