from __future__ import annotations

import pickle
import signal
import subprocess
import threading
import time
from itertools import pairwise
from pathlib import Path

import numpy as np
import pytest
from conftest import with_ctrl_c

import advplan
from advplan import planar


def box_robot(dof: int, half_width: float = 5.0) -> advplan.RobotModel:
    """A point in a dof-D box: prismatic joints, no geometry (every state valid)."""
    links = "".join(f'<link name="l{i}"/>' for i in range(dof + 1))
    joints = "".join(
        f'<joint name="j{i}" type="prismatic"><parent link="l{i}"/><child link="l{i + 1}"/><axis xyz="1 0 0"/>'
        f'<limit lower="{-half_width}" upper="{half_width}" effort="1" velocity="1"/></joint>' for i in range(dof))
    return advplan.RobotModel.from_urdf_string(f'<robot name="box{dof}">{links}{joints}</robot>')


def squared_length(prefixes: list[np.ndarray]) -> np.ndarray:
    """(Σ‖Δs‖)²: path dependent — a prefix's increment depends on the length before it."""
    return np.array([np.linalg.norm(np.diff(p, axis=0), axis=1).sum() ** 2 for p in prefixes])


@pytest.fixture(scope="module")
def maze() -> tuple[advplan.CollisionWorld, np.ndarray, np.ndarray]:
    return planar.example_maze()


def check_path(world: advplan.CollisionWorld, problem: advplan.PlanningProblem, result: advplan.PlanResult,
               resolution: float) -> None:
    path = result.path
    assert result.status == advplan.PlanStatus.exact
    np.testing.assert_array_equal(path[0], problem.start)
    assert np.linalg.norm(path[-1] - problem.goals[result.goal_index]) <= problem.goal_tolerance
    for a, b in pairwise(path):
        assert world.is_motion_valid(a, b, resolution)


def test_planar_maze_path_is_valid_and_cost_exact(maze) -> None:
    world, start, goal = maze
    problem = advplan.PlanningProblem(world, start, goal)
    settings = advplan.RrtStarSettings(max_iterations=3000, range=1.0, resolution=0.05, seed=3)
    result = advplan.RrtStar(settings).solve(problem)
    check_path(world, problem, result, 0.05)
    assert result.cost == pytest.approx(advplan.JointPathLength(2).evaluate_path(result.path), rel=1e-12)
    history = result.cost_history
    assert len(history) >= 2 and np.all(np.diff(history[:, 2]) <= 0), "anytime cost must never increase"
    assert np.all(np.diff(history[:, 0]) > 0)


def test_same_seed_same_result(maze) -> None:
    world, start, goal = maze
    problem = advplan.PlanningProblem(world, start, goal)
    settings = advplan.RrtStarSettings(max_iterations=1500, range=1.0, resolution=0.05, seed=11)
    a, b = advplan.RrtStar(settings).solve(problem), advplan.RrtStar(settings).solve(problem)
    np.testing.assert_array_equal(a.path, b.path)
    assert a.cost == b.cost and a.stats.nodes == b.stats.nodes and a.stats.rewires == b.stats.rewires
    settings.seed = 12
    assert not np.array_equal(advplan.RrtStar(settings).solve(problem).path, a.path)


@pytest.mark.parametrize("dof,iterations", [(2, 4000), (7, 5000)])
def test_free_space_converges_to_the_straight_line(dof: int, iterations: int) -> None:
    world = advplan.CollisionWorld(box_robot(dof))
    start, goal = np.full(dof, -4.0), np.full(dof, 4.0)
    problem = advplan.PlanningProblem(world, start, goal)
    # The default rule (a radius shrinking with n) with informed sampling gets within 3 % (2.2 % measured
    # in 7-D, where the old rule, neighbours within `range` only, stayed 55 % above).
    settings = advplan.RrtStarSettings(max_iterations=iterations, range=1.0, goal_bias=0.05, seed=1, resolution=0.5)
    result = advplan.RrtStar(settings).solve(problem)
    straight = np.linalg.norm(goal - start)
    assert result.status == advplan.PlanStatus.exact
    assert result.cost / straight - 1 < 0.03, f"{result.cost:.4f} vs straight {straight:.4f}"


def test_path_dependent_cost_stays_exact(maze) -> None:
    world, start, goal = maze
    cost = advplan.PythonCost(squared_length, "squared_length")
    problem = advplan.PlanningProblem(world, start, goal, cost=cost)
    settings = advplan.RrtStarSettings(max_iterations=800, range=1.0, resolution=0.05, seed=5)
    result = advplan.RrtStar(settings).solve(problem)
    check_path(world, problem, result, 0.05)
    assert result.stats.rewires > 0 and result.stats.cost_recomputations > 0
    fresh = cost.evaluate_path(result.path)
    assert result.cost == pytest.approx(fresh, rel=1e-12)
    # An edge-additive accounting (the sum of each edge's own cost) is measurably different.
    edge_sum = sum(squared_length([result.path[i:i + 2]])[0] for i in range(len(result.path) - 1))
    assert abs(edge_sum - fresh) > 0.1 * fresh
    assert np.all(np.diff(result.cost_history[:, 2]) <= 0)


NEIGHBOUR_RULES = {"shrinking_radius": {}, "k_nearest": {"neighbour_rule": "k_nearest"},
                   "fixed_radius": {"neighbour_rule": "fixed_radius", "neighbour_radius": 3.0}}


@pytest.mark.parametrize("rule", NEIGHBOUR_RULES)
@pytest.mark.parametrize("kind", ["additive", "path_dependent"])
def test_the_tree_stays_consistent_while_it_rewires(maze, kind: str, rule: str) -> None:
    """The planner checks its own tree every 25 iterations (links, no cycle, every up-to-date
    node's cost equal to a fresh evaluation of its prefix); it would raise on a violation."""
    world, start, goal = maze
    cost = advplan.JointPathLength(2) if kind == "additive" else advplan.PythonCost(squared_length, "squared_length")
    settings = advplan.RrtStarSettings(max_iterations=600, range=1.0, resolution=0.05, seed=5, check_tree_every=25,
                                       **NEIGHBOUR_RULES[rule])
    result = advplan.RrtStar(settings).solve(advplan.PlanningProblem(world, start, goal, cost=cost))
    assert result.status == advplan.PlanStatus.exact and result.stats.rewires > 50
    if kind == "path_dependent":
        assert result.stats.stale_marked > 0 and result.stats.cost_recomputations > 0


def test_the_tree_check_catches_a_cost_that_is_not_a_function_of_the_path(maze) -> None:
    world, start, goal = maze
    rng = np.random.default_rng(0)
    drifting = advplan.PythonCost(lambda prefixes: np.array(squared_length(prefixes)) * rng.uniform(1, 2, len(prefixes)))
    settings = advplan.RrtStarSettings(max_iterations=200, range=1.0, resolution=0.05, seed=5, check_tree_every=10)
    with pytest.raises(RuntimeError, match=r"tree check at iteration \d+: node \d+ has cost .*, a fresh evaluation"):
        advplan.RrtStar(settings).solve(advplan.PlanningProblem(world, start, goal, cost=drifting))
    with pytest.raises(ValueError, match="check_tree_every must be ≥ 0"):
        advplan.RrtStar(advplan.RrtStarSettings(check_tree_every=-1)).solve(advplan.PlanningProblem(world, start, goal))


def test_weighted_and_cartesian_costs(arm: advplan.RobotModel) -> None:
    world = advplan.CollisionWorld(arm)
    cartesian = advplan.CartesianPathLength(arm, ["elbow", "hand"])
    cost = advplan.WeightedSumCost([(1.0, advplan.JointPathLength(7)), (2.0, cartesian)])
    assert cost.is_additive and cost.feature_size == 6
    start, goal = np.array([0.5, 0.3, 0, 0.3, 0, 0, 0]), np.array([0.2, 1.2, 0.3, 1.0, 0, 0, 0])
    problem = advplan.PlanningProblem(world, start, goal, cost=cost)
    result = advplan.RrtStar(advplan.RrtStarSettings(max_iterations=1000, seed=2)).solve(problem)
    assert result.status == advplan.PlanStatus.exact
    assert result.cost == pytest.approx(cost.evaluate_path(result.path), rel=1e-9)
    hand = arm.link_positions(result.path, ["elbow", "hand"])
    by_hand = np.linalg.norm(np.diff(hand, axis=0), axis=2).sum()
    joint = np.linalg.norm(np.diff(result.path, axis=0), axis=1).sum()
    assert result.cost == pytest.approx(joint + 2.0 * by_hand, rel=1e-9)


def test_plan_many_is_independent_of_threads(maze) -> None:
    world, _, _ = maze
    rng = np.random.default_rng(0)
    problems = []
    while len(problems) < 6:
        a, b = rng.uniform(0, 10, 2), rng.uniform(0, 10, 2)
        if world.is_valid(a) and world.is_valid(b):
            problems.append(advplan.PlanningProblem(world, a, b))
    settings = advplan.RrtStarSettings(max_iterations=500, range=1.0, resolution=0.05, seed=9)
    one = advplan.plan_many(problems, settings, threads=1)
    three = advplan.plan_many(problems, settings, threads=3)
    for i, (x, y) in enumerate(zip(one, three)):
        np.testing.assert_array_equal(x.path, y.path)
        assert x.cost == y.cost
        single = advplan.RrtStar(advplan.RrtStarSettings(max_iterations=500, range=1.0, resolution=0.05,
                                                         seed=advplan.derive_seed(9, i))).solve(problems[i])
        np.testing.assert_array_equal(single.path, x.path)


def test_bad_input_gives_status_or_clear_error(maze) -> None:
    world, start, goal = maze
    planner = advplan.RrtStar(advplan.RrtStarSettings(max_iterations=100))
    inside = np.array([5.0, 5.0])
    assert planner.solve(advplan.PlanningProblem(world, inside, goal)).status == advplan.PlanStatus.invalid_start
    assert planner.solve(advplan.PlanningProblem(world, np.array([-1.0, 1.0]), goal)).status == \
        advplan.PlanStatus.invalid_start
    both_bad = np.array([inside, [11.0, 5.0]])
    result = planner.solve(advplan.PlanningProblem(world, start, both_bad))
    assert result.status == advplan.PlanStatus.invalid_goal and result.path.shape == (0, 2)
    partly = planner.solve(advplan.PlanningProblem(world, start, np.array([inside, goal])))
    assert partly.stats.valid_goals == 1
    there = planner.solve(advplan.PlanningProblem(world, start, start))  # already at the goal
    assert there.status == advplan.PlanStatus.exact and there.cost == 0.0 and there.path.shape == (1, 2)
    with pytest.raises(ValueError, match=r"start: expected shape \(2,\), got \(3,\)"):
        advplan.PlanningProblem(world, np.zeros(3), goal)
    with pytest.raises(ValueError, match=r"goals: expected shape \(N, 2\), got \(0, 3\)"):
        advplan.PlanningProblem(world, start, np.zeros((0, 3)))
    with pytest.raises(ValueError, match="goal set is empty"):
        planner.solve(advplan.PlanningProblem(world, start, np.zeros((0, 2))))
    with pytest.raises(ValueError, match="start: configuration entry 0 .* is nan"):
        planner.solve(advplan.PlanningProblem(world, np.array([np.nan, 1.0]), goal))
    with pytest.raises(ValueError, match="max_time_s must be positive"):
        advplan.RrtStar(advplan.RrtStarSettings(max_time_s=0.0)).solve(advplan.PlanningProblem(world, start, goal))
    with pytest.raises(ValueError, match="max_iterations must be positive"):
        advplan.RrtStar(advplan.RrtStarSettings(max_iterations=0)).solve(advplan.PlanningProblem(world, start, goal))
    with pytest.raises(TypeError, match="unknown setting 'max_iteration'"):
        advplan.RrtStarSettings(max_iteration=5)
    short = advplan.RrtStar(advplan.RrtStarSettings(max_iterations=3, goal_bias=0.0, range=0.1))
    assert short.solve(advplan.PlanningProblem(world, start, goal)).status == advplan.PlanStatus.iteration_limit
    approx = advplan.RrtStar(advplan.RrtStarSettings(max_iterations=3, goal_bias=0.0, range=0.1,
                                                     approximate_solutions=True))
    assert approx.solve(advplan.PlanningProblem(world, start, goal)).status == advplan.PlanStatus.approximate
    bad_cost = advplan.PythonCost(lambda prefixes: np.zeros(len(prefixes) + 1), "wrong_length")
    with pytest.raises(ValueError, match="expected .* costs"):
        planner.solve(advplan.PlanningProblem(world, start, goal, cost=bad_cost))


def test_ompl_baseline_solves_the_same_problem(maze) -> None:
    world, start, goal = maze
    problem = advplan.PlanningProblem(world, start, goal)
    settings = advplan.RrtStarSettings(max_iterations=2000, max_time_s=5.0, range=1.0, resolution=0.05)
    result = advplan.ompl_plan(problem, settings)
    check_path(world, problem, result, 0.05)
    assert result.cost == pytest.approx(advplan.JointPathLength(2).evaluate_path(result.path), rel=1e-9)
    with pytest.raises(ValueError, match="path length only"):
        advplan.ompl_plan(advplan.PlanningProblem(world, start, goal, cost=advplan.PythonCost(squared_length)),
                             settings)


@pytest.mark.parametrize("robot_name,link,joint,reference", [
    ("arm", "hand", "shoulder_0", [0.3, 1.0, 0.2, 1.0, 0.1, 0.2, 0.1]),
    ("panda", "panda_link7", "panda_joint1", [0.3, -0.4, 0.2, -2.0, 0.1, 1.6, 0.5]),
])
def test_goal_sets_reach_the_pose_and_spread(request: pytest.FixtureRequest, robot_name: str, link: str,
                                             joint: str, reference: list[float]) -> None:
    robot: advplan.RobotModel = request.getfixturevalue(robot_name)
    world = advplan.CollisionWorld(robot)
    reference = np.array(reference)
    assert world.is_valid(reference)
    target = robot.link_pose(reference, link)
    ik = advplan.solve_ik(robot, link, target, (robot.lower_limits + robot.upper_limits) / 2)
    assert ik.success and ik.position_error < 1e-4 and ik.orientation_error < 1e-3
    np.testing.assert_allclose(robot.link_pose(ik.q, link), target, atol=1e-3)
    assert np.all(ik.q >= robot.lower_limits) and np.all(ik.q <= robot.upper_limits)
    goals = advplan.sample_goal_set(world, link, target, joint, samples=20)
    assert len(goals) >= 8, f"only {len(goals)} of 20 goal configurations were valid"
    j = robot.joint_names.index(joint)
    for q in goals:
        assert world.is_valid(q)
        pose = robot.link_pose(q, link)
        assert np.linalg.norm(pose[:3, 3] - target[:3, 3]) < 1e-4
        np.testing.assert_allclose(pose[:3, :3], target[:3, :3], atol=2e-3)
    spread = (goals[:, j].max() - goals[:, j].min()) / (robot.upper_limits[j] - robot.lower_limits[j])
    assert spread > 0.3, f"the goal set covers only {spread:.0%} of {joint}'s range"
    with pytest.raises(ValueError, match="unknown chain joint 'elbow_9'"):
        advplan.sample_goal_set(world, link, target, "elbow_9")


def test_maze_command_draws_a_png(tmp_path) -> None:
    from advplan.cli import main

    out = tmp_path / "maze.png"
    assert main(["maze", "--out", str(out), "--iterations", "800"]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10_000


def test_neighbour_rule_settings_are_checked(maze) -> None:
    world, start, goal = maze
    problem = advplan.PlanningProblem(world, start, goal)
    with pytest.raises(ValueError, match="neighbour_rule must be"):
        advplan.RrtStarSettings(neighbour_rule="radius")
    with pytest.raises(ValueError, match="neighbour_radius is used by neighbour_rule fixed_radius only"):
        advplan.RrtStar(advplan.RrtStarSettings(neighbour_radius=1.0)).solve(problem)
    with pytest.raises(ValueError, match="fixed_radius needs a positive neighbour_radius"):
        advplan.RrtStar(advplan.RrtStarSettings(neighbour_rule="fixed_radius")).solve(problem)
    with pytest.raises(ValueError, match="shortcut_attempts"):
        advplan.RrtStar(advplan.RrtStarSettings(shortcut_attempts=-1)).solve(problem)


def test_shortcuts_lower_the_cost_and_keep_it_exact(maze) -> None:
    world, start, goal = maze
    for cost in (advplan.JointPathLength(2), advplan.PythonCost(squared_length, "squared_length")):
        problem = advplan.PlanningProblem(world, start, goal, cost=cost)
        settings = advplan.RrtStarSettings(max_iterations=1500, range=1.0, resolution=0.05, seed=2)
        plain = advplan.RrtStar(settings).solve(problem)
        settings.shortcut_attempts = 300
        shortened = advplan.RrtStar(settings).solve(problem)
        check_path(world, problem, shortened, 0.05)
        assert shortened.stats.shortcuts > 0 and shortened.cost < plain.cost
        assert shortened.cost == pytest.approx(cost.evaluate_path(shortened.path), rel=1e-12)
        assert shortened.cost_history[-1, 2] == shortened.cost and shortened.stats.time_shortcut_s > 0


def test_informed_sampling_needs_a_length_bound(maze) -> None:
    world, start, goal = maze
    length = advplan.JointPathLength(2)
    assert length.length_lower_bound == 1.0 and length.is_non_negative
    # A non-negative term keeps the sum's bound; a negative weight (or a Python cost, sign unknown) drops it.
    assert advplan.WeightedSumCost([(2.0, length), (1.0, advplan.JointPathLength(2))]).length_lower_bound == 3.0
    assert advplan.WeightedSumCost([(2.0, length), (-1.0, advplan.JointPathLength(2))]).length_lower_bound == 0.0
    assert advplan.PythonCost(squared_length).length_lower_bound == 0.0
    settings = advplan.RrtStarSettings(max_iterations=1500, range=1.0, resolution=0.05, seed=2)
    informed = advplan.RrtStar(settings).solve(advplan.PlanningProblem(world, start, goal))
    assert informed.stats.informed_samples > 0
    python = advplan.RrtStar(settings).solve(advplan.PlanningProblem(world, start, goal,
                                                                     cost=advplan.PythonCost(squared_length)))
    assert python.stats.informed_samples == 0
    settings.informed_sampling = False
    assert advplan.RrtStar(settings).solve(advplan.PlanningProblem(world, start, goal)).stats.informed_samples == 0


def test_a_plan_says_which_budget_ran_out(maze) -> None:
    world, start, goal = maze
    problem = advplan.PlanningProblem(world, start, goal)
    slow = {"range": 0.05, "goal_bias": 0.0}  # far too short a step to cross the maze in budget
    by_iterations = advplan.RrtStar(advplan.RrtStarSettings(max_iterations=200, **slow)).solve(problem)
    assert by_iterations.status == advplan.PlanStatus.iteration_limit and by_iterations.stats.iterations == 200
    by_time = advplan.RrtStar(advplan.RrtStarSettings(max_iterations=10**9, max_time_s=0.02, **slow)).solve(problem)
    assert by_time.status == advplan.PlanStatus.time_limit and by_time.stats.time_s >= 0.02


@pytest.mark.parametrize("planner", ["rrtstar", "bitstar", "rrtconnect"])
def test_ompl_planners_solve_the_same_problem(maze, planner: str) -> None:
    world, start, goal = maze
    problem = advplan.PlanningProblem(world, start, goal)
    settings = advplan.RrtStarSettings(max_iterations=10**6, max_time_s=0.5, range=1.0, resolution=0.05)
    result = advplan.ompl_plan(problem, settings, planner)
    check_path(world, problem, result, 0.05)
    assert result.cost == pytest.approx(advplan.JointPathLength(2).evaluate_path(result.path), rel=1e-9)
    assert len(result.cost_history) >= 1 and result.cost_history[-1, 2] == pytest.approx(result.cost)
    with pytest.raises(ValueError, match="planner must be"):
        advplan.ompl_plan(problem, settings, "prm")


def test_goal_connect_reaches_the_goal_in_fewer_iterations() -> None:
    """A goal sample is steered toward until reached: in free space the first solution comes after a
    handful of iterations, where one step per goal sample needs many more."""
    world = advplan.CollisionWorld(box_robot(7))
    problem = advplan.PlanningProblem(world, np.full(7, -4.0), np.full(7, 4.0))
    iterations = {}
    for connect in (True, False):
        settings = advplan.RrtStarSettings(max_iterations=20000, range=1.0, seed=3, resolution=0.5,
                                           stop_at_first_solution=True, goal_connect=connect)
        result = advplan.RrtStar(settings).solve(problem)
        assert result.status == advplan.PlanStatus.exact
        iterations[connect] = result.stats.iterations
    assert iterations[True] * 3 < iterations[False], iterations


@pytest.mark.parametrize("kind", ["additive", "path_dependent"])
def test_connect_first_plants_a_first_solution_that_rrt_star_improves(maze, kind: str) -> None:
    """connect_first: RRT-Connect's two trees meet within a few iterations where the one tree needs
    many; the path is planted under the root, the tree stays consistent (checked every 25
    iterations), RRT* improves the path, and the reported cost is a fresh evaluation's."""
    world, start, goal = maze
    cost = advplan.JointPathLength(2) if kind == "additive" else advplan.PythonCost(squared_length, "squared_length")
    problem = advplan.PlanningProblem(world, start, goal, cost=cost)
    results = {}
    for connect in (False, True):
        settings = advplan.RrtStarSettings(max_iterations=1500, range=1.0, resolution=0.05, seed=5, check_tree_every=25,
                                           connect_first=connect)
        results[connect] = advplan.RrtStar(settings).solve(problem)
        check_path(world, problem, results[connect], 0.05)
    planted, plain = results[True], results[False]
    assert planted.cost_history[0, 0] * 3 < plain.cost_history[0, 0], (planted.cost_history[0], plain.cost_history[0])
    assert planted.cost_history[-1, 2] < planted.cost_history[0, 2] and np.all(np.diff(planted.cost_history[:, 2]) <= 0)
    assert planted.cost == pytest.approx(cost.evaluate_path(planted.path), rel=1e-9)
    again = advplan.RrtStar(settings).solve(problem)
    np.testing.assert_array_equal(again.path, planted.path)


def test_connect_first_spends_the_budget_it_is_given(maze) -> None:
    """RRT-Connect's iterations are the plan's: two of them cannot cross the maze, and the plan stops
    there without a solution."""
    world, start, goal = maze
    settings = advplan.RrtStarSettings(max_iterations=2, range=1.0, resolution=0.05, seed=5, connect_first=True)
    result = advplan.RrtStar(settings).solve(advplan.PlanningProblem(world, start, goal))
    assert result.status == advplan.PlanStatus.iteration_limit and result.stats.iterations == 2
    assert result.stats.nodes == 1 and result.stats.motion_checks > 0


def test_goal_costs_weigh_which_goal_is_reached(maze) -> None:
    """Two goals of the maze: the planner goes to the nearer one, unless its terminal cost outweighs
    the detour; the reported cost is the path's plus the goal's; bad goal costs are refused by name."""
    world, start, goal = maze
    other = np.array([1.0, 9.0])  # the maze's free top-left corner, far from the goal
    goals = np.array([goal, other])
    settings = advplan.RrtStarSettings(max_iterations=3000, range=1.0, resolution=0.05, seed=2)
    free = advplan.RrtStar(settings).solve(advplan.PlanningProblem(world, start, goals))
    alone = [advplan.RrtStar(settings).solve(advplan.PlanningProblem(world, start, g)).cost for g in goals]
    assert alone[0] != pytest.approx(alone[1], rel=0.1)  # the maze makes one clearly nearer
    assert free.goal_index == int(np.argmin(alone)), (free.goal_index, alone)
    expensive = free.goal_index
    weighed = advplan.RrtStar(settings).solve(advplan.PlanningProblem(
        world, start, goals, goal_costs=np.where(np.arange(2) == expensive, 100.0, 0.25)))
    problem = advplan.PlanningProblem(world, start, goals)
    check_path(world, problem, weighed, 0.05)
    assert weighed.goal_index == 1 - expensive
    assert weighed.cost == pytest.approx(advplan.JointPathLength(2).evaluate_path(weighed.path) + 0.25, rel=1e-9)
    with pytest.raises(ValueError, match=r"goal_costs: expected shape \(2,\), got \(3,\)"):
        advplan.PlanningProblem(world, start, goals, goal_costs=np.zeros(3))
    with pytest.raises(ValueError, match=r"goal_costs\[1\] = -1.0+: terminal costs must be finite and ≥ 0"):
        advplan.RrtStar(settings).solve(advplan.PlanningProblem(world, start, goals, goal_costs=np.array([0.0, -1.0])))
    with pytest.raises(ValueError, match="goal_costs are not supported by the OMPL baseline"):
        advplan.ompl_plan(advplan.PlanningProblem(world, start, goals, goal_costs=np.zeros(2)), settings)


def _endless(world: advplan.CollisionWorld, queries: int = 1) -> tuple[list[advplan.PlanningProblem], advplan.RrtStarSettings]:
    """Free-space arm queries under a 60 s budget: RRT* keeps improving until something stops it."""
    rng = np.random.default_rng(3)
    robot = world.robot
    problems = [advplan.PlanningProblem(world, *rng.uniform(0.5 * robot.lower_limits, 0.5 * robot.upper_limits, (2, robot.dof)))
                for _ in range(queries)]
    return problems, advplan.RrtStarSettings(max_iterations=10**9, max_time_s=60.0, seed=1)


def test_a_stop_token_ends_plans_and_they_return_what_they_have(arm: advplan.RobotModel) -> None:
    world = advplan.CollisionWorld(arm)
    problems, settings = _endless(world, queries=5)
    for plan in (lambda stop: [advplan.RrtStar(settings).solve(problems[0], stop=stop)],
                 lambda stop: [advplan.ompl_plan(problems[0], settings, "rrtstar", stop=stop)],
                 lambda stop: advplan.plan_many(problems, settings, threads=2, stop=stop)):
        token = advplan.StopToken()
        timer = threading.Timer(0.5, token.stop)
        started = time.perf_counter()
        timer.start()
        results = plan(token)
        elapsed = time.perf_counter() - started
        timer.join()
        assert token.stopped and elapsed < 30, elapsed  # the budget is 60 s
        assert results[0].stopped and results[0].status == advplan.PlanStatus.exact and len(results[0].path) >= 2
        # plan_many's first two queries were running; the other three were never started.
        for result in results[2:]:
            assert result.stopped and result.status == advplan.PlanStatus.stopped and result.stats.iterations == 0
        assert pickle.loads(pickle.dumps(results[-1])).stopped == results[-1].stopped
    # A token stopped before the call: no query runs; without a solution the status says why.
    token = advplan.StopToken()
    token.stop()
    unsolved = advplan.RrtStar(settings).solve(problems[0], stop=token)
    assert unsolved.status == advplan.PlanStatus.stopped and unsolved.stopped and unsolved.stats.iterations == 0
    assert not advplan.RrtStar(advplan.RrtStarSettings(max_iterations=200)).solve(problems[0]).stopped


@pytest.mark.parametrize("call", ["solve", "plan_many", "ompl_plan"])
def test_ctrl_c_interrupts_a_plan_promptly(call: str, tmp_path) -> None:
    """SIGINT 1 s into a 60 s plan: KeyboardInterrupt, long before the budget (it came after the
    whole budget before: the planners held no signal check)."""
    script = tmp_path / "plan.py"
    script.write_text(f"""
import sys, time
import advplan
sys.path.insert(0, {str(Path(__file__).parent)!r})
from test_planning import _endless
problems, settings = _endless(advplan.CollisionWorld(advplan.human_arm()), queries=4)
calls = dict(solve=lambda: advplan.RrtStar(settings).solve(problems[0]),
             plan_many=lambda: advplan.plan_many(problems, settings, threads=2),
             ompl_plan=lambda: advplan.ompl_plan(problems[0], settings))
print("planning", flush=True)
started = time.perf_counter()
try:
    calls[{call!r}]()
except KeyboardInterrupt:
    print(f"interrupted after {{time.perf_counter() - started:.3f}} s", flush=True)
""")
    child = subprocess.Popen(with_ctrl_c([str(script)]), stdout=subprocess.PIPE, text=True)
    assert child.stdout.readline().strip() == "planning"
    time.sleep(1.0)
    sent = time.perf_counter()
    child.send_signal(signal.SIGINT)
    out, _ = child.communicate(timeout=50)
    latency = time.perf_counter() - sent
    assert child.returncode == 0 and out.startswith("interrupted after"), out
    assert latency < 20, latency  # the budget is 60 s; benchmarks/core.py measures the latency itself
