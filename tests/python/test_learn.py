"""The user's path: scene files, demonstration files, `learn` and `plan` (Python and the CLI)."""

from __future__ import annotations

import math
import re
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import advplan
from advplan.demonstrations import DemonstrationFileError, load_demonstrations, save_demonstrations
from advplan.learned import ensemble_members, key_point_deviation, propose_key_links
from advplan.scene import Obstacle, Scene, SceneFileError, load_scene

SCENE = """# a table under the arm, a post beside it
[[obstacle]]
name = "table"
shape = "box"
size = [1.0, 1.0, 0.05]
position = [0.4, -0.3, -0.45]

[[obstacle]]
name = "post"
shape = "cylinder"
size = [0.05, 1.0]
position = [-0.6, -0.8, 0.0]
rpy = [1.5707963267948966, 0.0, 0.0]
"""


def test_a_scene_file_becomes_the_world_it_describes(arm, tmp_path: Path) -> None:
    (tmp_path / "scene.toml").write_text(SCENE)
    scene = load_scene(tmp_path / "scene.toml")
    assert [o.name for o in scene.obstacles] == ["table", "post"]
    # rpy is URDF's: a quarter turn about x takes the cylinder's axis (z) to −y.
    post = scene.obstacles[1].pose()
    np.testing.assert_allclose(post[:3, 2], [0, -1, 0], atol=1e-12)
    np.testing.assert_allclose(post[:3, 3], [-0.6, -0.8, 0.0])
    world = scene.world(arm)
    assert sorted(world.obstacle_names) == ["post", "table"]
    np.testing.assert_allclose(world.obstacle_pose("post"), post)
    assert world.obstacle_shape("table").type == "box"
    # Written back and read again, the same obstacles.
    (tmp_path / "again.toml").write_text(scene.to_toml())
    assert load_scene(tmp_path / "again.toml") == scene


def test_a_mesh_obstacle_is_read_relative_to_the_scene_file(arm, shared_data: Path, tmp_path: Path) -> None:
    mesh = next((shared_data / "robots" / "panda" / "meshes").rglob("*.stl"))
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / mesh.name).write_bytes(mesh.read_bytes())
    (tmp_path / "scene.toml").write_text(f'[[obstacle]]\nshape = "mesh"\nfile = "meshes/{mesh.name}"\n'
                                         "scale = [2.0, 2.0, 2.0]\nposition = [0.5, 0, 0]\n")
    scene = load_scene(tmp_path / "scene.toml")
    assert scene.obstacles[0].name == "obstacle_0"
    assert Path(scene.obstacles[0].file) == (tmp_path / "meshes" / mesh.name).resolve()
    assert scene.world(arm).obstacle_shape("obstacle_0").type == "mesh"


@pytest.mark.parametrize(("text", "message"), [
    ("[[obstacle]]\nshape = 'box'\nsize = [1, 1", "not TOML"),
    ("[robot]\nurdf = 'x'\n", "unknown table or key 'robot'"),
    ("[[obstacle]]\nshape = 'cone'\nsize = [1]\n", "'shape' must be one of"),
    ("[[obstacle]]\nshape = 'box'\nsize = [1, 1]\n", "obstacle 0 ('obstacle_0'): 'size' must be 3 numbers"),
    ("[[obstacle]]\nshape = 'sphere'\nsize = [-0.1]\n", "'size' must be positive"),
    ("[[obstacle]]\nshape = 'sphere'\nsize = [0.1]\nposition = [0, 0, nan]\n", "'position' must be finite"),
    ("[[obstacle]]\nshape = 'sphere'\nsize = [0.1]\nquaternion = [1, 1, 0, 0]\n", "unit quaternion"),
    ("[[obstacle]]\nshape = 'sphere'\nsize = [0.1]\nrpy = [0, 0, 0]\nquaternion = [1, 0, 0, 0]\n", "not both"),
    ("[[obstacle]]\nshape = 'sphere'\nsize = [0.1]\ncolour = 'red'\n", "unknown key 'colour'"),
    ("[[obstacle]]\nshape = 'mesh'\nfile = 'nowhere.stl'\n", "does not exist"),
    ("[[obstacle]]\nname = 'a'\nshape = 'sphere'\nsize = [0.1]\n[[obstacle]]\nname = 'a'\nshape = 'sphere'\nsize = [0.2]\n",
     "obstacle 1: the name 'a' is taken"),
    ("[[obstacle]]\nshape = 'sphere'\nsize = [true]\n", "'size' must be 1 numbers"),
])
def test_bad_scene_files_are_refused_naming_file_obstacle_and_field(text: str, message: str, tmp_path: Path) -> None:
    (tmp_path / "scene.toml").write_text(text)
    with pytest.raises(SceneFileError, match=re.escape(message)) as error:
        load_scene(tmp_path / "scene.toml")
    assert str(tmp_path / "scene.toml") in str(error.value)


def test_a_scene_file_too_large_or_not_utf8_is_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "scene.toml").write_bytes(b"\xff\xfe")
    with pytest.raises(SceneFileError, match="not UTF-8"):
        load_scene(tmp_path / "scene.toml")
    (tmp_path / "scene.toml").write_text(SCENE)
    monkeypatch.setitem(advplan.scene.LIMITS, "bytes", 100)
    with pytest.raises(SceneFileError, match="more than the 100"):
        load_scene(tmp_path / "scene.toml")
    monkeypatch.setitem(advplan.scene.LIMITS, "bytes", 1 << 20)
    monkeypatch.setitem(advplan.scene.LIMITS, "obstacles", 1)
    with pytest.raises(SceneFileError, match="2 obstacles, more than the 1"):
        load_scene(tmp_path / "scene.toml")


def test_demonstration_files_round_trip_both_kinds(arm, tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    paths = [rng.uniform(arm.lower_limits, arm.upper_limits, (n, arm.dof)) for n in (2, 5, 3)]
    save_demonstrations(tmp_path / "joints.npz", paths, robot=arm)
    demos = load_demonstrations(tmp_path / "joints.npz", arm)
    assert demos.joint_names == arm.joint_names and not demos.key_points
    for a, b in zip(demos.paths, paths, strict=True):
        np.testing.assert_array_equal(a, b)
    # A file written with numpy alone, without names, is read too.
    np.savez(tmp_path / "plain.npz", states=np.concatenate(paths), lengths=[2, 5, 3])
    assert load_demonstrations(tmp_path / "plain.npz", arm).joint_names is None
    points = [arm.link_positions(p, ["shoulder", "elbow", "hand"]) for p in paths]
    save_demonstrations(tmp_path / "points.npz", points, roles=["shoulder", "elbow", "wrist"])
    demos = load_demonstrations(tmp_path / "points.npz")
    assert demos.key_points and demos.roles == ["shoulder", "elbow", "wrist"]
    np.testing.assert_array_equal(demos.paths[1], points[1])


def test_bad_demonstration_files_are_refused_naming_file_and_motion(arm, panda, tmp_path: Path) -> None:
    q = np.zeros((4, arm.dof))
    cases = {
        "width": ({"states": np.zeros((4, 6)), "lengths": [2, 2]}, "joint paths of 6 joints; the robot 'human_arm' has 7"),
        "names": ({"states": q, "lengths": [4], "joint_names": np.array(panda.joint_names)}, "recorded for the joints"),
        "limits": ({"states": np.r_[q[:3], [[9.0, 0, 0, 0, 0, 0, 0]]], "lengths": [2, 2]},
                   "motion 1, state 1: joint shoulder_0 = 9 is outside its limits"),
        "short": ({"states": q, "lengths": [3, 1]}, "motion 1 has 1 state"),
        "sum": ({"states": q, "lengths": [2, 3]}, "add up to 5, the file holds 4"),
        "negative": ({"states": q, "lengths": [6, -2]}, "'lengths' must be whole numbers"),
        "nan": ({"states": np.full((2, 7), np.nan), "lengths": [2]}, "finite"),
        "roles": ({"states": np.zeros((4, 3, 3)), "lengths": [4]}, "need 'roles'"),
        "role_count": ({"states": np.zeros((4, 3, 3)), "lengths": [4], "roles": np.array(["a", "b"])}, "with 2 roles"),
        "extra": ({"states": q, "lengths": [4], "colour": np.zeros(1)}, "unknown entry 'colour'"),
        "empty": ({"states": np.zeros((0, 7)), "lengths": np.zeros(0, np.int64)}, "no motions"),
    }
    for name, (arrays, message) in cases.items():
        np.savez(tmp_path / f"{name}.npz", **arrays)
        with pytest.raises(DemonstrationFileError, match=re.escape(message)) as error:
            load_demonstrations(tmp_path / f"{name}.npz", arm)
        assert str(tmp_path / f"{name}.npz") in str(error.value), name
    np.savez(tmp_path / "pickle.npz", states=np.array([object()], dtype=object), lengths=[1])
    with pytest.raises(DemonstrationFileError, match="not a readable npz"):
        load_demonstrations(tmp_path / "pickle.npz", arm)
    (tmp_path / "text.npz").write_text("not a zip")
    with pytest.raises(DemonstrationFileError, match="not a readable npz"):
        load_demonstrations(tmp_path / "text.npz", arm)


def test_key_links_are_proposed_where_the_usual_arms_bend(arm, panda, iiwa) -> None:
    assert propose_key_links(panda) == ["panda_link2", "panda_link4", "panda_link7"]
    assert propose_key_links(iiwa) == ["lbr_iiwa_link_2", "lbr_iiwa_link_4", "lbr_iiwa_link_7"]
    # The human arm's shoulder is three joints at one point: its second link sits at the shoulder.
    shoulder, elbow, wrist = propose_key_links(arm)
    q = np.zeros(arm.dof)
    np.testing.assert_allclose(arm.link_positions(q, [shoulder, elbow, wrist]), arm.link_positions(q, ["shoulder", "elbow", "wrist"]))


def test_the_ensemble_is_the_last_networks_with_the_first_kept() -> None:
    assert ensemble_members(0, 3, True) == []
    assert [ensemble_members(i, 3, True) for i in (1, 2, 3, 4, 6)] == [[1], [1, 2], [1, 2, 3], [1, 3, 4], [1, 5, 6]]
    assert [ensemble_members(i, 3, False) for i in (4, 6)] == [[2, 3, 4], [4, 5, 6]]
    assert ensemble_members(5, 1, True) == [5]


def test_key_point_deviation_is_zero_for_the_same_motion_and_grows_with_distance(arm) -> None:
    a = np.linspace(np.zeros(arm.dof), np.full(arm.dof, 0.4), 5)
    assert key_point_deviation(arm, ["elbow", "hand"], a, a) == 0.0
    # The same motion with other waypoints is the same motion.
    assert key_point_deviation(arm, ["elbow", "hand"], a, a[[0, 2, 4]]) < 1e-9
    b = a.copy()
    b[:, 3] += 0.3
    assert key_point_deviation(arm, ["elbow", "hand"], a, b) > key_point_deviation(arm, ["elbow", "hand"], a, a + 0.01) > 0


def _demonstrations(arm, count: int) -> list[np.ndarray]:
    """Paths of the human arm planned around a box that the learner is never shown."""
    seen = advplan.CollisionWorld(arm)
    seen.add_obstacle("unseen", advplan.Shape.box(0.14, 0.14, 0.14), [0.30, -0.40, 0.05])
    rng = np.random.default_rng(0)
    settings = advplan.RrtStarSettings(max_iterations=800, range=0.5, resolution=0.05, seed=1, connect_first=True)
    paths: list[np.ndarray] = []
    while len(paths) < count:
        start = np.clip([1.2, 0.2, 0.0, 0.3, 0.0, 0.0, 0.0] + rng.normal(0, 0.2, 7), arm.lower_limits, arm.upper_limits)
        target = np.eye(4)
        target[:3, 3] = [0.5, rng.uniform(-0.55, -0.25), rng.uniform(0.2, 0.3)]
        goals = advplan.sample_goal_set(seen, "hand", target, "shoulder_2", 4, advplan.IkSettings(orientation=False, seed=len(paths)))
        if seen.is_valid(start) and len(goals):
            goal = goals[[int(np.argmin(np.linalg.norm(goals - start, axis=1)))]]
            result = advplan.RrtStar(settings).solve(advplan.PlanningProblem(seen, start, goal))
            if result.status == advplan.PlanStatus.exact:
                paths.append(result.path)
    return paths


def _quick_settings():
    from advplan import discriminator as D
    from advplan.adversarial import LOOP_NEIGHBOURS, LoopSettings

    return LoopSettings(iterations=1, training=D.TrainingSettings(epochs=2, min_steps=40, progress=False),
                        planner={"max_iterations": 200, "range": 0.5, "resolution": 0.05, **LOOP_NEIGHBOURS})


def test_learn_writes_a_model_that_plans_and_resumes(arm, tmp_path: Path) -> None:
    pytest.importorskip("torch")
    save_demonstrations(tmp_path / "demos.npz", _demonstrations(arm, 6), robot=arm)
    (tmp_path / "scene.toml").write_text(SCENE)
    run = tmp_path / "run"
    model = advplan.learn("human_arm", tmp_path / "demos.npz", tmp_path / "scene.toml", run, settings=_quick_settings(),
                          progress=False)
    assert model.iteration == 1 and len(model.networks) == 1 and sorted(model.world.obstacle_names) == ["post", "table"]
    results = advplan.runs.read_json(run / "results.json")["iterations"]
    assert [m["iteration"] for m in results] == [0, 1]
    assert {"deviation_m", "heldout_solved", "heldout_deviation_m"} <= set(results[0]) and "heldout_auc" in results[1]
    assert (run / "learning.png").stat().st_size > 0 and "| 1 |" in (run / "results.md").read_text()
    # One of six held out (a share of 0.2, rounded), planned every iteration.
    assert len(advplan.runs.load_paths(run / "heldout_demonstrations.npz")) == 1
    demo = load_demonstrations(tmp_path / "demos.npz").paths[0]
    result = advplan.LearnedModel.load(run).plan(demo[0], demo[-1], seed=3)
    assert result.status == advplan.PlanStatus.exact and model.world.is_valid(result.path).all()
    again = advplan.LearnedModel.load(run).plan(demo[0], demo[-1], seed=3)
    np.testing.assert_array_equal(again.path, result.path)
    # Planning with it needs no PyTorch: a process where torch cannot be imported plans the same path.
    code = ("import sys; sys.modules['torch'] = None; import advplan, numpy as np; "
            f"r = advplan.LearnedModel.load({str(run)!r}).plan(np.array({demo[0].tolist()}), np.array({demo[-1].tolist()}), seed=3); "
            "print(len(r.path), repr(float(r.cost)))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == [str(len(result.path)), repr(float(result.cost))]
    # The naive model (iteration 0) plans with path length alone: another cost.
    naive = advplan.LearnedModel.load(run, iteration=0)
    assert naive.networks == [] and naive.cost().name == "joint_path_length"
    # A finished run resumed is the same run; with other inputs it is refused before anything changes.
    with pytest.raises(FileExistsError, match="already holds a learn run"):
        advplan.learn("human_arm", tmp_path / "demos.npz", tmp_path / "scene.toml", run, settings=_quick_settings(), progress=False)
    advplan.learn("human_arm", tmp_path / "demos.npz", tmp_path / "scene.toml", run, settings=_quick_settings(),
                  progress=False, resume=True)
    assert advplan.runs.read_json(run / "results.json")["iterations"] == results
    scene_text = (run / "scene.toml").read_text()
    with pytest.raises(ValueError, match="other scene"):
        advplan.learn("human_arm", tmp_path / "demos.npz", None, run, settings=_quick_settings(), progress=False, resume=True)
    assert (run / "scene.toml").read_text() == scene_text


def test_learn_refuses_inputs_that_cannot_work(arm, panda, tmp_path: Path) -> None:
    pytest.importorskip("torch")
    paths = _demonstrations(arm, 2)
    save_demonstrations(tmp_path / "demos.npz", paths, robot=arm)
    (tmp_path / "wall.toml").write_text("[[obstacle]]\nshape = 'sphere'\nsize = [3.0]\n")
    with pytest.raises(ValueError, match="query 0's start is not valid in the scene"):
        advplan.learn("human_arm", tmp_path / "demos.npz", tmp_path / "wall.toml", tmp_path / "a", settings=_quick_settings())
    points = [arm.link_positions(p, ["shoulder", "elbow", "hand"]) for p in paths]
    save_demonstrations(tmp_path / "points.npz", points, roles=["shoulder", "elbow", "wrist"])
    with pytest.raises(ValueError, match="pass queries="):
        advplan.learn("human_arm", tmp_path / "points.npz", None, tmp_path / "b", settings=_quick_settings())
    with pytest.raises(ValueError, match="give one key link per role"):
        advplan.learn("human_arm", tmp_path / "points.npz", None, tmp_path / "c", key_links=["elbow", "hand"])
    with pytest.raises(FileNotFoundError, match="no such URDF file"):
        advplan.learn(tmp_path / "robot.urdf", tmp_path / "demos.npz", None, tmp_path / "d")
    assert not any((tmp_path / name).exists() for name in "abcd")


def test_learn_from_key_point_demonstrations_with_queries(arm, tmp_path: Path) -> None:
    pytest.importorskip("torch")
    from advplan.adversarial import Query

    paths = _demonstrations(arm, 4)
    points = [arm.link_positions(p, ["shoulder", "elbow", "hand"]) for p in paths]
    save_demonstrations(tmp_path / "points.npz", points, roles=["shoulder", "elbow", "wrist"])
    queries = [Query(p[0], p[-1][None]) for p in paths]
    model = advplan.learn("human_arm", tmp_path / "points.npz", None, tmp_path / "run", queries=queries,
                          key_links=["shoulder", "elbow", "hand"], settings=_quick_settings(), progress=False)
    assert model.iteration == 1 and model.encoder.key_links == ["shoulder", "elbow", "hand"]
    results = advplan.runs.read_json(tmp_path / "run" / "results.json")["iterations"]
    assert "deviation_m" not in results[1] and results[1]["solved"] > 0


def test_the_command_line_learns_and_plans(arm, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("torch")
    from advplan.cli import main

    paths = _demonstrations(arm, 5)
    save_demonstrations(tmp_path / "demos.npz", paths, robot=arm)
    run = tmp_path / "run"
    assert main(["learn", "--robot", "human_arm", "--demos", str(tmp_path / "demos.npz"), "--out", str(run),
                 "--iterations", "0", "--planner-iterations", "200"]) == 0
    out = capsys.readouterr().out
    assert "key links (proposed; --key-links to choose): shoulder_1_link,elbow,wrist" in out and "| 0 |" in out
    start, goal = (",".join(repr(float(v)) for v in q) for q in (paths[0][0], paths[0][-1]))
    assert main(["plan", "--model", str(run), "--start", start, "--goal", goal, "--out", str(tmp_path / "path.npz")]) == 0
    (path,) = load_demonstrations(tmp_path / "path.npz", arm).paths
    np.testing.assert_allclose(path[[0, -1]], paths[0][[0, -1]], atol=0.011)
    # Joint values that begin with '-' are values, not options.
    negative = ",".join(["-0.1"] * 7)
    capsys.readouterr()
    main(["plan", "--model", str(run), "--start", start, "--goal", negative, "--max-iterations", "50"])  # parsed: no SystemExit
    assert "<PlanResult" in capsys.readouterr().out
    with pytest.raises(SystemExit, match="--start takes 7 comma-separated joint values"):
        main(["plan", "--model", str(run), "--start", "1,2", "--goal", goal])
    with pytest.raises(SystemExit, match="no model.json"):
        main(["plan", "--model", str(tmp_path), "--start", start, "--goal", goal])
    with pytest.raises(SystemExit, match="--package takes PREFIX=FOLDER"):
        main(["learn", "--robot", "r.urdf", "--package", "nofolder", "--demos", "d.npz", "--out", str(tmp_path / "x")])


def test_obstacle_poses_follow_the_quaternion(arm) -> None:
    half = math.sqrt(0.5)
    pose = Obstacle("o", "box", (1, 1, 1), (1, 2, 3), (half, 0, 0, half)).pose()  # a quarter turn about z
    np.testing.assert_allclose(pose[:3, 0], [0, 1, 0], atol=1e-12)
    assert Scene().world(arm).obstacle_names == []


def test_a_urdf_without_an_srdf_gets_its_collision_pairs_by_sampling(shared_data: Path, tmp_path: Path,
                                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    from advplan.cli import main
    from advplan.robots import sampled_collision_matrix

    folder = shared_data / "robots" / "panda"
    urdf, package = folder / "urdf" / "panda_collision.urdf", {"example-robot-data/robots/panda_description": str(folder)}
    bare = advplan.RobotModel.from_urdf_file(str(urdf), tip_link="panda_hand", package_map=package)
    q = np.random.default_rng(1).uniform(bare.lower_limits, bare.upper_limits, (500, bare.dof))
    assert not advplan.CollisionWorld(bare).is_valid(q).any()  # link1 and link3 always overlap
    entries = sampled_collision_matrix(bare, samples=1000)
    assert ("panda_link1", "panda_link3", "Default") in entries and ("panda_link0", "panda_link1", "Adjacent") in entries
    assert {reason for *_, reason in entries} == {"Adjacent", "Default", "Never"}
    assert entries == sampled_collision_matrix(bare, samples=1000)  # seeded
    # The command writes it as an SRDF the loader reads; with it, most configurations are valid.
    assert main(["srdf", str(urdf), "--tip-link", "panda_hand", "--package", f"{next(iter(package))}={folder}",
                 "--samples", "1000", "-o", str(tmp_path / "panda.srdf")]) == 0
    robot = advplan.RobotModel.from_urdf_file(str(urdf), tip_link="panda_hand", package_map=package,
                                              srdf=str(tmp_path / "panda.srdf"), group="arm")
    assert robot.dof == 7 and advplan.CollisionWorld(robot).is_valid(q).mean() > 0.4
    # A learn run's robot given without an SRDF gets one, computed once, with a warning that says so.
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    spec = advplan.RobotSpec.of(urdf, tip_link="panda_hand", package_map=package)
    with pytest.warns(UserWarning, match="no SRDF given; the self-collision pairs to skip were found by sampling 10000"):
        loaded = spec.load()
    (cached,) = (tmp_path / "cache" / "advplan" / "srdf").glob("*.srdf")
    stamp = cached.stat().st_mtime_ns
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # said once per robot and process: learn loads it three times
        spec.load()
    assert cached.stat().st_mtime_ns == stamp and advplan.CollisionWorld(loaded).is_valid(q).mean() > 0.4
    with pytest.raises(SystemExit, match="--samples must be ≥ 1"):
        main(["srdf", str(urdf), "--samples", "0"])
