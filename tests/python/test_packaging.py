"""`pip install .` must give a working package: build the wheel and import from it alone."""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy

REPO = Path(__file__).resolve().parents[2]


def test_wheel_holds_module_stubs_and_data(tmp_path: Path) -> None:
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-build-isolation", "--no-deps", "-q",
                    "-w", str(tmp_path), str(REPO)], check=True)
    (wheel,) = tmp_path.glob("advplan-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert any(n.startswith("advplan/_core.") and n.endswith(".so") for n in names)
    for expected in ["advplan/_core/__init__.pyi", "advplan/_core/model.pyi", "advplan/_core/collision.pyi",
                     "advplan/py.typed", "advplan/data/robots/human_arm/human_arm.urdf", "advplan/cli.py"]:
        assert expected in names, expected
    unpacked = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(unpacked)
    # -S: no site processing, so the editable install's import hook stays out; numpy comes from
    # PYTHONPATH instead.
    numpy_site = Path(numpy.__file__).resolve().parents[1]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(unpacked), str(numpy_site)])}
    out = subprocess.run([sys.executable, "-S", "-c", "import advplan; print(advplan.__file__); print(advplan.human_arm())"],
                         env=env, cwd=tmp_path, check=True, capture_output=True, text=True).stdout
    assert str(unpacked) in out and "7 dof" in out
