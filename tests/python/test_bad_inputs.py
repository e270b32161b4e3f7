"""Bad inputs that the other test files do not already cover (docs/bad-inputs.md lists them all):
each gets a clear error or an explicit status, never a crash or a silently wrong answer."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

import advplan
from advplan import discriminator as D
from advplan import mocap, planar
from advplan.experiments import human as X


@pytest.fixture(scope="module")
def world(arm) -> advplan.CollisionWorld:
    return advplan.CollisionWorld(arm)


def test_nan_and_infinity_in_poses(arm, world) -> None:
    with pytest.raises(ValueError, match="obstacle 's': pose contains NaN or infinity"):
        world.add_obstacle("s", advplan.Shape.sphere(0.1), np.array([np.nan, 0.0, 0.0]))
    target = np.eye(4)
    target[0, 3] = np.inf
    with pytest.raises(ValueError, match="target: contains NaN or infinity"):
        advplan.solve_ik(arm, "hand", target, np.zeros(7))
    with pytest.raises(ValueError, match=r"entry 0 \(joint 'shoulder_0'\) is nan"):
        advplan.solve_ik(arm, "hand", np.eye(4), np.full(7, np.nan))
    with pytest.raises(ValueError, match="radius must be positive and finite, got inf"):
        advplan.Shape.sphere(float("inf"))


def test_dtypes(arm) -> None:
    with pytest.raises(TypeError, match="expected real numbers, got an array of complex128"):
        arm.forward_kinematics(np.zeros(7, dtype=complex))
    with pytest.raises(TypeError, match="incompatible function arguments"):
        arm.forward_kinematics(np.array(["a"] * 7))
    with pytest.raises(ValueError, match="is nan"):  # None becomes NaN, which is refused
        arm.forward_kinematics(np.array([None] * 7))
    for q in (np.zeros(7, dtype=np.float32), np.zeros(7, dtype=int), [0] * 7, np.zeros((7, 2))[:, 0]):
        assert arm.forward_kinematics(q).shape == (len(arm.link_names), 4, 4)


def test_empty_arrays(arm, world) -> None:
    with pytest.raises(ValueError, match=r"q: expected shape \(7,\), got \(0,\)"):
        arm.forward_kinematics(np.zeros(0))
    assert arm.forward_kinematics(np.zeros((0, 7))).shape == (0, len(arm.link_names), 4, 4)
    assert world.is_valid(np.zeros((0, 7))).shape == (0,)
    assert advplan.plan_many([], advplan.RrtStarSettings(max_iterations=10)) == []
    with pytest.raises(ValueError, match="real: no samples"):
        D.train_discriminator(np.zeros((0, 30, 6)), np.zeros((4, 30, 6)))


def test_start_or_goal_outside_the_limits_and_unreachable_goals(arm, world) -> None:
    planner = advplan.RrtStar(advplan.RrtStarSettings(max_iterations=50))
    assert planner.solve(advplan.PlanningProblem(world, np.full(7, 3.0), np.zeros((1, 7)))).status == \
        advplan.PlanStatus.invalid_start
    goal = np.zeros(7)
    goal[3] = 5.0  # the elbow's upper limit is π
    assert planner.solve(advplan.PlanningProblem(world, np.zeros(7), goal[None])).status == advplan.PlanStatus.invalid_goal
    far = np.eye(4)
    far[0, 3] = 5.0
    result = advplan.solve_ik(arm, "hand", far, np.zeros(7), advplan.IkSettings(orientation=False, attempts=2))
    assert not result.success and result.position_error > 4 and arm.within_limits(result.q)
    assert advplan.sample_goal_set(world, "hand", far, "shoulder_2", 4, advplan.IkSettings(orientation=False)).shape == (0, 7)
    # A wall across the whole maze: the goal is valid but cannot be reached.
    walled, start, goal = planar.example_maze()
    planar.add_polygon(walled, "barrier", np.array([[4.6, -1.0], [5.4, -1.0], [5.4, 11.0], [4.6, 11.0]]))
    blocked = advplan.RrtStar(advplan.RrtStarSettings(max_iterations=500, range=1.0)).solve(
        advplan.PlanningProblem(walled, start, goal))
    assert blocked.status == advplan.PlanStatus.iteration_limit and blocked.path.shape == (0, 2)


def test_zero_and_negative_budgets_and_settings(world) -> None:
    problem = advplan.PlanningProblem(world, np.zeros(7), np.full((1, 7), 0.1))
    with pytest.raises(ValueError, match="range must be positive and finite, got -1"):
        advplan.RrtStar(advplan.RrtStarSettings(range=-1.0)).solve(problem)
    with pytest.raises(ValueError, match="max_time_s must be positive, got -1"):
        advplan.RrtStar(advplan.RrtStarSettings(max_time_s=-1.0)).solve(problem)
    with pytest.raises(ValueError, match="threads must be at least 1, got 0"):
        advplan.plan_many([problem], advplan.RrtStarSettings(max_iterations=10), threads=0)
    with pytest.raises(ValueError, match="goal_tolerance must be non-negative and finite"):
        advplan.RrtStar(advplan.RrtStarSettings(max_iterations=10)).solve(
            advplan.PlanningProblem(world, np.zeros(7), np.full((1, 7), 0.1), goal_tolerance=float("nan")))


def joint(name: str, parent: str, child: str, extra: str = '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>',
          kind: str = "revolute") -> str:
    return f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>{extra}</joint>'


def link(name: str, geometry: str = "") -> str:
    return f'<link name="{name}"><collision><geometry>{geometry}</geometry></collision></link>' if geometry else f'<link name="{name}"/>'


def robot(*parts: str) -> str:
    return '<robot name="r">' + "".join(parts) + "</robot>"


BAD_URDFS = [
    ("missing link", robot(link("a"), joint("j", "a", "b")), r"<urdf string>:1: invalid URDF: joint 'j' names a missing child link 'b'"),
    ("loop", robot(link("a"), link("b"), link("c"), joint("j1", "a", "b"), joint("j2", "b", "c"), joint("j3", "c", "a")),
     r"no root link \(the joints form a loop\)"),
    ("two roots", robot(link("a"), link("b"), link("c"), joint("j1", "a", "c"), joint("j2", "b", "c")), "link 'c' is the child of two joints"),
    ("unconnected links", robot(link("a"), link("b")), r"two or more root links \('a', 'b'\)"),
    ("a loop beside the tree", robot(link("r"), link("b"), link("c"), joint("j1", "b", "c"), joint("j2", "c", "b")),
     "some links form a loop not connected to the root"),
    ("duplicate link", robot(link("a"), link("a"), link("b"), joint("j", "a", "b")), "<urdf string>:1: invalid URDF: link 'a' is not unique"),
    ("duplicate joint", robot(link("a"), link("b"), link("c"), joint("j", "a", "b"), joint("j", "b", "c")),
     "joint 'j' is not unique"),
    ("mesh scale zero", robot(link("a"), link("b", '<mesh filename="/no/such.stl" scale="0 0 0"/>'), joint("j", "a", "b")),
     "scale must be finite and non-zero|cannot open mesh file"),
    ("mesh scale nan", robot(link("a"), link("b", '<mesh filename="x.stl" scale="nan 1 1"/>'), joint("j", "a", "b")),
     r"Mesh scale was specified, but could not be parsed"),
    ("not a mesh", robot(link("a"), link("b", '<mesh filename="/etc/hostname"/>'), joint("j", "a", "b")),
     "cannot read mesh file '/etc/hostname'"),
    ("missing mesh", robot(link("a"), link("b", '<mesh filename="/no/such.stl"/>'), joint("j", "a", "b")),
     "cannot open mesh file '/no/such.stl'"),
    ("negative sphere", robot(link("a"), link("b", '<sphere radius="-1"/>'), joint("j", "a", "b")),
     "collision sphere: radius must be positive and finite"),
    ("box of nan", robot(link("a"), link("b", '<box size="nan 1 1"/>'), joint("j", "a", "b")),
     r"Could not parse collision element for Link \[b\]"),
    ("zero cylinder", robot(link("a"), link("b", '<cylinder radius="0" length="1"/>'), joint("j", "a", "b")),
     "collision cylinder: radius must be positive"),
    ("reversed limits", robot(link("a"), link("b"), joint("j", "a", "b", '<axis xyz="0 0 1"/><limit lower="1" upper="-1" effort="1" velocity="1"/>')),
     r"joint 'j' has invalid limits \[1, -1\]"),
    ("zero axis", robot(link("a"), link("b"), joint("j", "a", "b", '<axis xyz="0 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/>')),
     "zero or non-finite axis"),
    ("nan origin", robot(link("a"), link("b"), joint("j", "a", "b", '<origin xyz="nan 0 0"/><axis xyz="0 0 1"/>'
                                                   '<limit lower="-1" upper="1" effort="1" velocity="1"/>')),
     r"Malformed parent origin element for joint \[j\]"),
    ("not UTF-8", robot(link("a\udcf5")), r"robot.urdf:1:30: not URDF text: byte 30 is not UTF-8"),
    ("a NUL byte", robot(link("a")) + "\x00<robot/>", r"<urdf string>:1:\d+: not URDF text: a NUL byte"),
    ("empty", "", "malformed URDF XML"),
    ("garbage", "\x01garbage", "malformed URDF XML"),
]


@pytest.mark.parametrize("name,xml,message", BAD_URDFS, ids=[b[0] for b in BAD_URDFS])
def test_bad_urdfs(name: str, xml: str, message: str, tmp_path: Path) -> None:
    path = tmp_path / "robot.urdf"  # through a file: the bytes exactly as written
    path.write_bytes(xml.encode("utf-8", "surrogateescape"))
    with pytest.raises(advplan.Error, match=message.replace("<urdf string>", str(path))):
        advplan.RobotModel.from_urdf_file(str(path))


def test_an_srdf_that_is_not_utf8_is_refused(tmp_path: Path) -> None:
    srdf = tmp_path / "arm.srdf"
    srdf.write_bytes(b'<robot name="human_arm">\n<group name="arm\xf5"/>\n</robot>\n')
    with pytest.raises(advplan.Error, match=r"arm\.srdf:2:\d+: not SRDF text: byte \d+ is not UTF-8"):
        advplan.RobotModel.from_urdf_file(str(advplan.data_dir() / "robots/human_arm/human_arm.urdf"), srdf=str(srdf))


def test_motion_files_that_are_not_text(tmp_path: Path) -> None:
    path = tmp_path / "binary.bvh"
    path.write_bytes(b"HIERARCHY\nROOT Hips\n\xff\xfe\n")
    with pytest.raises(mocap.MocapError, match=r"binary\.bvh:3: not a BVH text file"):
        mocap.read_bvh(path)


def test_a_run_folders_wall_time_adds_up_across_invocations_and_a_bad_record_is_refused(tmp_path: Path) -> None:
    from advplan.runs import RunClock, RunFolderError

    first = RunClock(tmp_path)
    spent = first.record()
    assert json.loads((tmp_path / RunClock.FILE).read_text()) == {"seconds": spent}
    assert RunClock(tmp_path).seconds() >= spent  # a resumed run starts from what was spent
    for bad in ('{"seconds": -1}', '{"seconds": "1"}', '{"seconds": NaN}', '[1]', '{}', '{"seconds": true}'):
        (tmp_path / RunClock.FILE).write_text(bad)
        with pytest.raises(RunFolderError, match=r"wall_time\.json: expected"):
            RunClock(tmp_path)


def test_a_run_folder_with_a_half_written_iteration_resumes_to_the_same_results(shared_data: Path, tmp_path: Path) -> None:
    """What a kill leaves behind — an iteration's partial folder, or an iteration folder without its
    metrics (written last) — is redone on resume; the results equal an uninterrupted run's."""
    settings = X.HumanSettings.quick()
    database = shared_data / "cmu-mocap"
    whole = tmp_path / "whole"
    X.HumanExperiment(settings, database, whole, cache_dir=tmp_path).run(progress=False)
    broken = tmp_path / "broken"
    shutil.copytree(whole, broken)
    shutil.rmtree(broken / "iteration_001")
    (broken / ".iteration_001.partial").mkdir()
    (broken / ".iteration_001.partial" / "paths.npz").write_bytes(b"half a file")
    (broken / "iteration_001").mkdir()
    (broken / "iteration_001" / "weights.safetensors").write_bytes(b"\x00" * 10)
    X.HumanExperiment(settings, database, broken, cache_dir=tmp_path).run(resume=True, progress=False)
    timing = ("seconds", "_s")

    def figures(run: Path) -> list[dict]:
        records = json.loads((run / "results.json").read_text())["iterations"]
        return [{k: v for k, v in r.items() if not k.endswith(timing)} for r in records]

    assert figures(broken) == figures(whole)
    assert not (broken / ".iteration_001.partial").exists()


def test_plan_many_under_stress_is_deterministic(arm, tmp_path: Path) -> None:
    """Sixteen threads on a two-core machine, many queries, the discriminator in the cost (per-thread
    buffers in the encoder and the network) and a Python cost (the GIL taken from worker threads):
    the same results as one thread, twice. tools/test-sanitize.sh runs this under ASan and UBSan."""
    world = advplan.CollisionWorld(arm)
    world.add_obstacle("sphere", advplan.Shape.sphere(0.12), np.array([0.25, -0.28, 0.10]))
    encoder = advplan.MotionEncoder(arm)
    torch_model = D.Discriminator()
    network = advplan.DiscriminatorNetwork.load(str(D.export_discriminator(torch_model, tmp_path / "d.safetensors",
                                                                         key_links=encoder.key_links)))
    learned = advplan.WeightedSumCost([(1.0, advplan.JointPathLength(7)), (2.0, advplan.DiscriminatorCost(encoder, network))])
    python_cost = advplan.PythonCost(lambda prefixes: np.array([float(len(p)) * 1e-3 for p in prefixes]), "states")
    rng = np.random.default_rng(5)
    problems = []
    while len(problems) < 48:
        a, b = rng.uniform(arm.lower_limits, arm.upper_limits), rng.uniform(arm.lower_limits, arm.upper_limits)
        if world.is_valid(a) and world.is_valid(b):
            cost = (learned, python_cost, None)[len(problems) % 3]
            problems.append(advplan.PlanningProblem(world, a, b[None], cost=cost) if cost is not None
                            else advplan.PlanningProblem(world, a, b[None]))
    settings = advplan.RrtStarSettings(max_iterations=300, range=0.5, resolution=0.05, seed=3)
    one = advplan.plan_many(problems, settings, threads=1)
    for _ in range(2):
        many = advplan.plan_many(problems, settings, threads=16)
        for x, y in zip(one, many):
            assert x.status == y.status and x.cost == y.cost
            np.testing.assert_array_equal(x.path, y.path)


#: The bad weight files in tests/fuzz/regressions/safetensors/ (tools/make-bad-weights.py writes
#: them) and what loading each must say: the file, and the tensor or metadata entry at fault.
BAD_WEIGHTS = Path(__file__).resolve().parents[1] / "fuzz" / "regressions" / "safetensors"
BAD_WEIGHT_FILES = {
    "negative-offsets": r"tensor 'fc.bias': data_offsets \[-1000,-996\] are not two integers ≥ 0",
    "offset-2^64-1": r"tensor 'fc.bias' is truncated: its data ends at byte 18446744073709551615 of the data section",
    "offset-beyond-2^64": r"tensor 'fc.bias': data_offsets \[1.8446744073709552e\+19,1.8446744073709552e\+19\] are not two integers",
    "offsets-reversed": r"tensor 'fc.bias': data_offsets \[\d+,\d+\] end before they begin",
    "offsets-overlap": r"tensor 'conv1.\w+' overlaps tensor 'fc.bias'",
    "offset-past-end": r"tensor '[\w.]+' is truncated: its data ends at byte \d+ of the data section, which has \d+",
    "bytes-owned-by-nobody": r"bytes \d+–\d+ of the data section belong to no tensor",
    "tensor-not-in-network": r"tensor 'extra' is not part of the network the metadata describes",
    "negative-dimension": r"tensor 'fc.bias': shape \[-1\] is not a list of integers in \[0, 2\^31\]",
    "integer-with-suffix": r"metadata 'samples' is not an integer: '8abc'",
    "integer-with-space": r"metadata 'width' is not an integer: ' 6'",
    "fractional-channels": r"metadata 'channels' is not a JSON list of integers: '\[4, 4.5\]'",
    "channels-not-a-list": r"metadata 'channels' is not a JSON list of integers",
    "metadata-not-an-object": r"'__metadata__' is not a JSON object",
}


@pytest.mark.parametrize("name", sorted(BAD_WEIGHT_FILES))
def test_bad_weight_files_are_refused_naming_file_and_tensor(name: str, tmp_path: Path) -> None:
    copy = tmp_path / f"{name}.safetensors"
    shutil.copyfile(BAD_WEIGHTS / copy.name, copy)
    with pytest.raises(advplan.Error, match=re.escape(f"weights file '{copy}'") + ".*" + BAD_WEIGHT_FILES[name]):
        advplan.DiscriminatorNetwork.load(str(copy))


def test_every_kept_bad_weight_file_has_its_expected_message() -> None:
    kept = {p.name.removesuffix(".safetensors") for p in BAD_WEIGHTS.glob("*.safetensors")}
    assert kept == set(BAD_WEIGHT_FILES)


def test_a_weight_file_too_large_is_refused_before_it_is_read(tmp_path: Path) -> None:
    huge = tmp_path / "huge.safetensors"
    with huge.open("wb") as handle:
        handle.truncate((256 << 20) + 1)  # sparse: nothing is written, the size is what is checked
    with pytest.raises(advplan.Error, match=r"huge.safetensors' is 268435457 bytes, more than the 256 MiB"):
        advplan.DiscriminatorNetwork.load(str(huge))


def test_key_links_are_compared_by_name_and_required(tmp_path: Path, arm) -> None:
    encoder = advplan.MotionEncoder(arm)  # shoulder, elbow, hand
    wrist = D.export_discriminator(D.Discriminator(), tmp_path / "wrist.safetensors", key_links=["shoulder", "elbow", "wrist"])
    with pytest.raises(ValueError, match=r'trained on key links \["shoulder","elbow","wrist"\], the encoder uses \["shoulder","elbow","hand"\]'):
        advplan.DiscriminatorCost(encoder, advplan.DiscriminatorNetwork.load(str(wrist)))
    raw = wrist.read_bytes()
    size = int.from_bytes(raw[:8], "little")
    header = json.loads(raw[8:8 + size])
    del header["__metadata__"]["key_links"]
    text = json.dumps(header).encode()
    unnamed = tmp_path / "unnamed.safetensors"
    unnamed.write_bytes(len(text).to_bytes(8, "little") + text + raw[8 + size:])
    with pytest.raises(ValueError, match="names no 'key_links'"):
        advplan.DiscriminatorCost(encoder, advplan.DiscriminatorNetwork.load(str(unnamed)))


def test_a_continuous_joint_is_refused_by_both_planners(tmp_path: Path) -> None:
    """Distances and interpolation treat joints as intervals: a continuous joint would be planned
    the long way round past ±π, so the planners refuse it, naming it."""
    path = tmp_path / "spinner.urdf"
    path.write_text(robot(link("base"), link("arm", '<box size="0.1 0.1 0.5"/>'),
                          joint("spin", "base", "arm", '<axis xyz="0 0 1"/>', kind="continuous")))
    world = advplan.CollisionWorld(advplan.RobotModel.from_urdf_file(str(path)))
    problem = advplan.PlanningProblem(world, np.array([3.0]), np.array([[-3.0]]))
    for plan in (advplan.RrtStar().solve, lambda p: advplan.ompl_plan(p, advplan.RrtStarSettings())):
        with pytest.raises(ValueError, match="joint 'spin' is continuous; the planners treat joints as intervals"):
            plan(problem)


def test_a_cost_of_another_dimension_or_robot_is_refused(arm, world, shared_data: Path, tmp_path: Path) -> None:
    """The README's query with a JointPathLength of 3 joints summed three of the arm's seven in
    silence, and one of 12 read past every state's end: both planners now refuse them, as they do
    a DiscriminatorCost whose encoder runs forward kinematics on another robot."""
    start, goal = np.zeros(7), np.full(7, 0.3)
    hand = advplan.CartesianPathLength(arm, ["hand"])
    for dof in (3, 12):
        cost = advplan.WeightedSumCost([(1.0, advplan.JointPathLength(dof)), (0.5, advplan.PythonCost(lambda p: [0.0] * len(p)))])
        assert cost.dof == dof
        problem = advplan.PlanningProblem(world, start, goal, cost=cost)
        for plan in (advplan.RrtStar().solve, lambda p: advplan.ompl_plan(p, advplan.RrtStarSettings())):
            with pytest.raises(ValueError, match=rf"term 0: cost 'joint_path_length' measures states of {dof} joints, the robot "
                                                 rf"'human_arm' has 7 \(expected 7, got {dof}\)"):
                plan(problem)
        with pytest.raises(ValueError, match="measures states of 7 joints, an earlier term of"):
            advplan.WeightedSumCost([(1.0, advplan.JointPathLength(dof)), (0.5, hand)])
    with pytest.raises(ValueError, match="path: expected shape"):
        advplan.JointPathLength(12).evaluate_path(np.zeros((2, 7)))
    with pytest.raises(ValueError, match="dof must be at least 1"):
        advplan.JointPathLength(0)
    panda = advplan.panda(shared_data / "robots" / "panda", collision="primitives")
    encoder = advplan.MotionEncoder(panda, ["panda_link2", "panda_link4", "panda_link7"])
    weights = D.export_discriminator(D.Discriminator(), tmp_path / "panda.safetensors", key_links=encoder.key_links)
    learned = advplan.DiscriminatorCost(encoder, advplan.DiscriminatorNetwork.load(str(weights)))
    for cost, who in ((advplan.CartesianPathLength(panda, ["panda_link7"]), "cost 'cartesian_path_length'"),
                      (learned, r"cost 'discriminator' \(its encoder\)")):
        with pytest.raises(ValueError, match=who + r" runs forward kinematics on robot 'panda' \(7 joints: panda_joint1, .*\), "
                                                   r"the problem's robot is 'human_arm' \(7 joints: "):
            advplan.RrtStar().solve(advplan.PlanningProblem(world, start, goal, cost=cost))
    assert advplan.PythonCost(lambda p: [0.0] * len(p), dof=7).dof == 7
    with pytest.raises(ValueError, match="cost 'python' measures states of 5 joints"):
        advplan.RrtStar().solve(advplan.PlanningProblem(world, start, goal, cost=advplan.PythonCost(lambda p: [0.0] * len(p), dof=5)))
