"""The new user's test: the wheel installed into a fresh virtual environment outside the repository,
first without PyTorch (planning only), then with it (learning): two arms loaded from their URDFs,
arms by name once the `robots` extra is installed,
a behaviour learned from demonstration and scene files with `advplan learn`, a path planned with
`advplan plan`, and the run shown by the viewer in headless Chromium."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import advplan
from advplan.demonstrations import save_demonstrations

#: The PyTorch the project develops with (the Makefile's pin): an open range would fetch a CUDA build.
TORCH = "torch==2.13.0"

#: Run by the fresh environment's Python before torch is there.
WITHOUT_TORCH = """
import sys
import advplan
panda = advplan.RobotSpec.of(sys.argv[1], srdf=sys.argv[2], group="arm", package_map={sys.argv[3]: sys.argv[4]}).load()
print(advplan.human_arm().dof, panda.name, panda.dof)
try:
    advplan.learn
except ImportError as error:
    print("learn:", error)
"""

#: Run by the fresh environment's Python after `pip install 'advplan[robots]'`: arms by name.
BY_NAME = """
import advplan
print(advplan.panda().dof, advplan.kuka_iiwa().dof, advplan.robot("ur5").dof)
"""

#: Run by the fresh environment's Python once torch is there: the viewer on the learn run.
VIEW = """
import sys
from advplan import view
viewer = view.serve(sys.argv[1], port=int(sys.argv[2]), host="127.0.0.1", iteration=1)
try:
    shot = view.screenshot(viewer, sys.argv[3], profile=sys.argv[4])
finally:
    viewer.stop()
severe = [e["message"] for e in shot.console if e["level"] == "SEVERE"]
print(shot.arm_pixels, len(severe), severe[:3])
"""


def panda_demonstrations(panda: advplan.RobotModel, count: int) -> list[np.ndarray]:
    """The Panda's motions from its left to its right around a 10 cm box that the learner never sees."""
    seen = advplan.CollisionWorld(panda)
    seen.add_obstacle("unseen", advplan.Shape.box(0.14, 0.14, 0.14), [0.45, 0.0, 0.45])
    rng = np.random.default_rng(0)
    settings = advplan.RrtStarSettings(max_iterations=1500, range=0.5, resolution=0.05, seed=2, connect_first=True)
    paths: list[np.ndarray] = []
    for attempt in range(20 * count):
        start = np.clip(np.array([0.9, -0.3, 0.0, -2.2, 0.0, 1.9, 0.785]) + rng.normal(0, 0.15, 7),
                        panda.lower_limits, panda.upper_limits)
        target = np.eye(4)
        target[:3, 3] = [0.35, -0.45, 0.40] + rng.uniform(0, 1) * np.array([0.15, 0.15, -0.10])
        goals = advplan.sample_goal_set(seen, "panda_hand", target, "panda_joint1", 8,
                                        advplan.IkSettings(orientation=False, seed=attempt))
        if not seen.is_valid(start) or not len(goals):
            continue
        goal = goals[[int(np.argmin(np.linalg.norm(goals - start, axis=1)))]]
        result = advplan.RrtStar(settings).solve(advplan.PlanningProblem(seen, start, goal))
        if result.status == advplan.PlanStatus.exact:
            paths.append(result.path)
            if len(paths) == count:
                return paths
    raise AssertionError(f"only {len(paths)} of {count} demonstrations planned")


def run(command: list[str], **kwargs) -> str:
    done = subprocess.run(command, capture_output=True, text=True, check=False, **kwargs)
    assert done.returncode == 0, f"{' '.join(command)} exited {done.returncode}:\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
    return done.stdout


def test_a_new_user_installs_the_wheel_learns_from_files_plans_and_views(wheel: Path, shared_data: Path,
                                                                         tmp_path: Path) -> None:
    panda_folder = shared_data / "robots" / "panda"
    urdf, srdf = panda_folder / "urdf" / "panda_collision.urdf", panda_folder / "srdf" / "panda.srdf"
    package = "example-robot-data/robots/panda_description"
    home = tmp_path / "user"  # outside the repository: nothing of the source tree is importable from here
    home.mkdir()
    env_dir = home / "env"
    run([sys.executable, "-m", "venv", str(env_dir)])
    python, advplan_cli = env_dir / "bin" / "python", env_dir / "bin" / "advplan"
    clean = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    pip = [str(python), "-m", "pip", "install", "-q", "--disable-pip-version-check"]
    run([*pip, str(wheel)], env=clean, timeout=900)

    # Planning only: both arms load, and learning says what it needs.
    (home / "without_torch.py").write_text(textwrap.dedent(WITHOUT_TORCH))
    out = run([str(python), "without_torch.py", str(urdf), str(srdf), package, str(panda_folder)], cwd=home, env=clean)
    assert out.splitlines()[0] == "7 panda 7"
    assert "pip install 'advplan[train]'" in out

    # The robots by name, from the description packages the extra brings (no folder of the user's).
    run([*pip, f"{wheel}[robots]"], env=clean, timeout=900)
    (home / "by_name.py").write_text(textwrap.dedent(BY_NAME))
    assert run([str(python), "by_name.py"], cwd=home, env=clean).split() == ["7", "7", "6"]

    # The user's files: demonstrations of the Panda (joint paths with its joint names) and a scene.
    panda = advplan.panda(panda_folder, collision="primitives")
    save_demonstrations(home / "demos.npz", panda_demonstrations(panda, 6), robot=panda)
    (home / "scene.toml").write_text('[[obstacle]]\nname = "wall"\nshape = "box"\nsize = [0.05, 1.2, 1.0]\n'
                                     "position = [-0.45, 0.0, 0.5]\n")  # behind the arm

    # Learning: torch (the CPU build the project pins), safetensors and the viewer's packages added.
    run([*pip, TORCH, "safetensors>=0.4", "viser>=1.0,<2", "selenium>=4.10"], env=clean, timeout=1200)
    out = run([str(advplan_cli), "learn", "--robot", str(urdf), "--srdf", str(srdf), "--group", "arm",
               "--package", f"{package}={panda_folder}", "--demos", "demos.npz", "--scene", "scene.toml",
               "--out", "runs/mine", "--iterations", "1", "--planner-iterations", "300"], cwd=home, env=clean, timeout=1200)
    assert "key links (proposed; --key-links to choose): panda_link2,panda_link4,panda_link7" in out
    results = json.loads((home / "runs" / "mine" / "results.json").read_text())["iterations"]
    assert [m["iteration"] for m in results] == [0, 1] and results[1]["solved"] > 0
    demo = advplan.demonstrations.load_demonstrations(home / "runs" / "mine" / "demonstrations.npz", panda).paths[0]
    start, goal = (",".join(repr(float(v)) for v in q) for q in (demo[0], demo[-1]))
    run([str(advplan_cli), "plan", "--model", "runs/mine", "--start", start, "--goal", goal, "--out", "path.npz"],
        cwd=home, env=clean)
    (path,) = advplan.demonstrations.load_demonstrations(home / "path.npz", panda).paths
    world = advplan.scene.load_scene(home / "scene.toml").world(panda)
    assert world.is_valid(path).all() and np.linalg.norm(path[-1] - demo[-1]) <= 0.011

    # The run in the browser: the Panda drawn among its scene, no console errors.
    from test_view import free_port

    (home / "view.py").write_text(textwrap.dedent(VIEW))
    out = run([str(python), "view.py", "runs/mine", str(free_port()), str(tmp_path / "view.png"), str(tmp_path / "profile")],
              cwd=home, env=clean, timeout=600)
    pixels, severe, _ = out.strip().splitlines()[-1].split(" ", 2)
    assert int(pixels) > 300, f"the arm's colour is missing from the screenshot ({tmp_path / 'view.png'})"
    assert severe == "0", out


@pytest.mark.parametrize("kind", ["joint", "key_point"])
def test_learn_runs_show_in_the_viewer_data(kind: str, arm, tmp_path: Path) -> None:
    """What the viewer reads from a learn run: its robot, its scene, the demonstrations and plans."""
    pytest.importorskip("torch")
    from test_learn import SCENE, _demonstrations, _quick_settings

    from advplan import view
    from advplan.adversarial import Query

    paths = _demonstrations(arm, 5)
    (tmp_path / "scene.toml").write_text(SCENE)
    if kind == "joint":
        save_demonstrations(tmp_path / "demos.npz", paths, robot=arm)
        queries = None
    else:
        save_demonstrations(tmp_path / "demos.npz", [arm.link_positions(p, ["shoulder", "elbow", "hand"]) for p in paths],
                            roles=["shoulder", "elbow", "wrist"])
        queries = [Query(p[0], p[-1][None]) for p in paths]
    advplan.learn("human_arm", tmp_path / "demos.npz", tmp_path / "scene.toml", tmp_path / "run", queries=queries,
                  key_links=["shoulder", "elbow", "hand"], settings=_quick_settings(), progress=False)
    shown = view.RunView.load(tmp_path / "run")
    assert shown.kind == "learn" and shown.robot.name == "human_arm" and shown.trace_links == ("elbow", "hand")
    assert [o.name for o in shown.scene.obstacles] == ["table", "post"] and sorted(shown.iterations) == [0, 1]
    assert len(shown.demonstrations) == (4 if kind == "joint" else 5)  # one of five held out when the queries are the demonstrations'
    assert shown.demonstrations[0].ndim == (2 if kind == "joint" else 3)
