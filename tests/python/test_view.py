"""`advplan view` in a real browser: Debian's headless Chromium (tools/ensure-system-deps.sh browser,
which `make test` runs), driven by selenium through the system's chromedriver (view.screenshot),
loads the page of a quick sphere run; the 3-D canvas must draw the arm (its colour in the
screenshot) and the console must stay free of errors."""

from __future__ import annotations

import io
import shutil
import socket
from pathlib import Path

import numpy as np
import pytest

from advplan import cli, view
from advplan.experiments import human as X
from advplan.experiments import sphere as S


@pytest.fixture(scope="module")
def sphere_run(tmp_path_factory) -> Path:
    run = tmp_path_factory.mktemp("sphere")
    S.SphereExperiment(S.SphereSettings.quick(), run).run(progress=False)
    return run


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_the_viewer_draws_the_arm_in_headless_chromium_without_console_errors(sphere_run: Path, tmp_path: Path) -> None:
    viewer = view.serve(sphere_run, port=free_port(), host="127.0.0.1", iteration=1)
    try:
        shot = view.screenshot(viewer, tmp_path / "view.png", profile=tmp_path / "profile")
    finally:
        viewer.stop()
    assert shot.arm_pixels > 300, f"the arm's colour is missing from the screenshot ({shot.arm_pixels} pixels; {tmp_path / 'view.png'})"
    errors = [entry["message"] for entry in shot.console if entry["level"] == "SEVERE"]
    assert not errors, errors
    assert any("Connected!" in entry["message"] for entry in shot.console), "the page never connected to the viewer's websocket"
    assert any("WebGL support: true" in e["message"] and "contextCreationFailed: false" in e["message"] for e in shot.console)
    # Not blank: the grid, the sphere, the plans and the panel make many colours.
    import matplotlib.image

    rgb = matplotlib.image.imread(io.BytesIO(shot.png), format="png")[..., :3]
    assert len(np.unique((rgb * 255).astype(np.uint8).reshape(-1, 3), axis=0)) > 100


def test_run_views_load_both_experiments_and_refuse_what_is_not_a_run(sphere_run: Path, shared_data: Path, tmp_path: Path) -> None:
    shown = view.RunView.load(sphere_run)
    assert shown.kind == "sphere" and sorted(shown.iterations) == [0, 1] and shown.sphere is not None
    assert len(shown.iterations[1]) == len(shown.iterations[0]) > 0 and shown.demonstrations
    study = tmp_path / "study"
    shutil.copytree(sphere_run, study / "default" / "seed_0")
    assert view.RunView.load(study).folder == study / "default" / "seed_0"  # a study shows its first run
    human = tmp_path / "human"
    X.HumanExperiment(X.HumanSettings.quick(), shared_data / "cmu-mocap", human, cache_dir=tmp_path).run(progress=False)
    shown = view.RunView.load(human)
    assert shown.kind == "human" and sorted(shown.iterations) == [0, 1]
    assert len(shown.humans) == len(shown.iterations[0]) and shown.humans[0].shape[1:] == (3, 3)
    (tmp_path / "empty").mkdir()
    with pytest.raises(FileNotFoundError, match="no run here"):
        view.RunView.load(tmp_path / "empty")
    with pytest.raises(SystemExit, match=r"advplan view: .*empty: no run here"):
        cli.main(["view", str(tmp_path / "empty")])
