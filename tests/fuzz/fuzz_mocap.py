"""atheris target for the motion capture readers: `python fuzz_mocap.py {bvh|asf|amc} [libFuzzer flags]`.

The fuzzed bytes are written to a file and read as users' files are read; a file that loads is also
put through forward kinematics and arm extraction. advplan.mocap.MocapError (a ValueError naming
file and line) is the one clean refusal: any other exception, a hang or a crash is a finding.
AMC files are read against the skeleton in ADVPLAN_FUZZ_ASF (CMU subject 09 by default).
"""

from __future__ import annotations

import inspect
import os
import sys
import tempfile
from pathlib import Path

import atheris

from advplan import human_motion, mocap


def _instrument(module) -> None:
    """Coverage instrumentation of every function and method the module defines (in place). Done
    after import rather than with atheris.instrument_imports: an editable install wraps advplan's
    loader, and atheris cannot instrument through the wrapper."""
    for _, member in inspect.getmembers(module):
        if inspect.isfunction(member) and member.__module__ == module.__name__:
            atheris.instrument_func(member)
        elif inspect.isclass(member) and member.__module__ == module.__name__:
            for _, method in inspect.getmembers(member, inspect.isfunction):
                atheris.instrument_func(method)


_instrument(mocap)
_instrument(human_motion)

KIND = sys.argv.pop(1) if len(sys.argv) > 1 and sys.argv[1] in ("bvh", "asf", "amc") else "bvh"
FILE = Path(tempfile.gettempdir()) / f"advplan-fuzz-{os.getpid()}.{KIND}"
SKELETON = None
if KIND == "amc":
    SKELETON = mocap.read_asf(os.environ.get("ADVPLAN_FUZZ_ASF", Path(__file__).resolve().parents[3]
                                             / "shared" / "data" / "cmu-mocap" / "asf-amc" / "09" / "09.asf"))


def test_one_input(data: bytes) -> None:
    FILE.write_bytes(data)
    try:
        if KIND == "bvh":
            motion = mocap.read_bvh(FILE)
            if len(motion.frames) > 1 and {"Spine1", "RightArm", "RightForeArm", "RightHand", "LeftArm", "LeftForeArm",
                                           "LeftHand"} <= set(motion.joints):
                human_motion.bvh_arms(motion)
            elif len(motion.frames) > 1:
                motion.positions()
        elif KIND == "asf":
            skeleton = mocap.read_asf(FILE)
            for name in list(skeleton.bones)[:3]:
                skeleton.bones[name].direction.sum()
        else:
            motion = mocap.read_amc(FILE, SKELETON)
            mocap.amc_transforms(SKELETON, motion, ["rhumerus", "rradius", "rwrist:end"])
    except mocap.MocapError:
        pass


if __name__ == "__main__":
    atheris.Setup(sys.argv, test_one_input)
    atheris.Fuzz()
