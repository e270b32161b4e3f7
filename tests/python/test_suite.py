"""The suite of scenes: its split, the behaviour tests on hand-made motions, and a quick run where the
learned cost beats the naive planner."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import advplan
from advplan import runs
from advplan.adversarial import AdversarialLoop, LoopSettings, with_loop
from advplan.experiments import suite


def test_the_suite_spans_robots_behaviours_and_goal_modes_in_both_halves() -> None:
    assert len(suite.SCENES) >= 8
    assert set(suite.TUNING) | set(suite.REPORTING) == set(suite.SCENES) and not set(suite.TUNING) & set(suite.REPORTING)
    for half in (suite.TUNING, suite.REPORTING):
        scenes = [suite.SCENES[n] for n in half]
        assert {s.robot for s in scenes} == {"human_arm", "panda", "iiwa"}
        assert {s.behaviour for s in scenes} == {"avoid", "region", "approach"}
        assert {s.goal_set_size == 1 for s in scenes} == {True, False}


@pytest.fixture(scope="module")
def sphere_scene() -> suite.SceneExperiment:
    return suite.SceneExperiment(suite.SCENES["human_sphere"], suite.SuiteSettings.quick(), "/nonexistent")


def test_a_motion_through_the_obstacle_fails_and_one_around_it_shows_the_behaviour(sphere_scene) -> None:
    experiment, goal = sphere_scene, np.zeros(3)
    judge = experiment.judge(goal)
    rng = np.random.default_rng(0)
    samples = rng.uniform(experiment.robot.lower_limits, experiment.robot.upper_limits, (4000, experiment.robot.dof))
    inside = samples[~judge.is_valid(samples)]
    outside = samples[judge.is_valid(samples) & experiment.demonstrator(goal).is_valid(samples)]
    assert len(inside) and len(outside) > 1
    # Through: from a free configuration into the sphere and out again.
    through = np.stack([outside[0], inside[0], outside[1]])
    assert not experiment.shows_behaviour(through, goal)
    # Around: the demonstrator's own plan between two free configurations, checked densely.
    planner = advplan.RrtStarSettings(max_iterations=3000, range=0.5, resolution=0.02, seed=1)
    around = advplan.RrtStar(planner).solve(advplan.PlanningProblem(experiment.demonstrator(goal), outside[0], outside[1][None]))
    assert around.status == advplan.PlanStatus.exact
    assert experiment.shows_behaviour(around.path, goal)
    # A single state is no motion.
    assert not experiment.shows_behaviour(outside[:1], goal)


def test_an_approach_plate_moves_with_the_goal() -> None:
    experiment = suite.SceneExperiment(suite.SCENES["human_approach"], suite.SuiteSettings.quick(), "/nonexistent")
    goal = np.array(suite.SCENES["human_approach"].goal_from)
    (query,), _ = experiment.queries([experiment.starts(1, 0)[0]], goal[None], seed=0)
    end = query.goals[0]
    # The hand at the goal, lowered by 7 cm, is in the plate; the same state judged for a goal far
    # away is free: the plate stands where the query's goal is.
    hand = experiment.robot.link_positions(end, ["hand"])[0]
    assert np.allclose(hand, goal, atol=0.02)
    lower = advplan.solve_ik(experiment.robot, "hand", _pose(goal - [0, 0, 0.07]), end, advplan.IkSettings(orientation=False))
    assert lower.success
    assert not experiment.judge(goal).is_valid(lower.q)
    assert experiment.judge(goal + [0, 0, 0.5]).is_valid(lower.q)


def _pose(position: np.ndarray) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, 3] = position
    return pose


def test_keep_first_network_keeps_iteration_one_in_the_ensemble(tmp_path: Path, arm) -> None:
    world = advplan.CollisionWorld(arm)
    encoder = advplan.MotionEncoder(arm)
    demos = [np.linspace(np.zeros(7), np.full(7, 0.3), 5)]
    members = {}
    for keep in (False, True):
        loop = AdversarialLoop(world, encoder, demos, [], LoopSettings(ensemble=3, keep_first_network=keep), tmp_path, progress=False)
        members[keep] = [[int(p.parent.name[-3:]) for p in loop.weights_for(i)] for i in range(1, 7)]
    # weights_for gives the earlier iterations' networks; the iteration's own is added to them.
    assert members[False] == [[], [1], [1, 2], [2, 3], [3, 4], [4, 5]]
    assert members[True] == [[], [1], [1, 2], [1, 3], [1, 4], [1, 5]]


def test_restarts_keep_each_querys_cheapest_plan(tmp_path: Path, arm) -> None:
    """With restarts=2 a query's plan is the cheaper of two, the first of which is the plan one
    restart gives (the same seed): never dearer than it, and cheaper somewhere; the naive planner
    (no networks) plans once."""
    import torch

    from advplan import discriminator as D

    world = advplan.CollisionWorld(arm)
    world.add_obstacle("sphere", advplan.Shape.sphere(0.12), np.array([0.25, -0.28, 0.1]))
    encoder = advplan.MotionEncoder(arm, edge_step=0.15)
    torch.manual_seed(0)
    weights = D.export_discriminator(D.Discriminator(), tmp_path / "d.safetensors", key_links=encoder.key_links, edge_step=0.15)
    rng = np.random.default_rng(2)
    queries = [advplan.adversarial.Query(*rng.uniform(0.4 * arm.lower_limits, 0.4 * arm.upper_limits, (2, 7)))
               for _ in range(8)]
    demos = [np.linspace(np.zeros(7), np.full(7, 0.3), 5)]
    plans = {}
    for restarts in (1, 2):
        settings = LoopSettings(restarts=restarts, planner={**LoopSettings().planner, "max_iterations": 300})
        loop = AdversarialLoop(world, encoder, demos, queries, settings, tmp_path / f"r{restarts}", progress=False)
        plans[restarts] = loop.plan(queries, [weights], iteration=1)
        if restarts == 2:
            naive = loop.plan(queries, [], iteration=0)
    one, best = [r.cost for r in plans[1]], [r.cost for r in plans[2]]
    assert all(b <= a for a, b in zip(one, best)) and any(b < a for a, b in zip(one, best)), (one, best)
    assert [r.path.tobytes() for r in naive] == [r.path.tobytes() for r in AdversarialLoop(
        world, encoder, demos, queries, LoopSettings(planner={**LoopSettings().planner, "max_iterations": 300}),
        tmp_path / "r0", progress=False).plan(queries, [], iteration=0)]
    with pytest.raises(ValueError, match="restarts must be ≥ 1"):
        AdversarialLoop(world, encoder, demos, queries, LoopSettings(restarts=0), tmp_path / "bad", progress=False)


def test_on_a_tiny_scene_the_learned_cost_beats_naive_over_three_seeds(tmp_path: Path, shared_data: Path) -> None:
    """panda_box, quick: 6 training queries a seed. Measured: naive 1 of 18 pooled, iteration 1 12 of 18."""
    out = tmp_path / "suite"
    result = subprocess.run([sys.executable, "-m", "advplan.cli", "suite", "--quick", "--seeds", "3", "--scene", "panda_box",
                             "--robots", str(shared_data / "robots"), "--out", str(out)],
                            capture_output=True, text=True, timeout=600, check=True)
    assert "panda_box" in result.stdout
    report = json.loads((out / "results.json").read_text())
    (entry,) = report["scenes"]
    assert [r["iteration"] for r in entry["iterations"]] == [0, 1]
    for row in entry["iterations"]:
        for part in ("training", "heldout"):
            pooled = row[part]
            assert pooled["queries"] > 0 and pooled["rate"] == pooled["successes"] / pooled["queries"]
    naive, learned = entry["iterations"][0], entry["iterations"][1]
    assert learned["training"]["rate"] >= naive["training"]["rate"] + 0.3
    assert learned["heldout"]["rate"] > naive["heldout"]["rate"]
    assert (out / "suite.png").read_bytes()[:4] == b"\x89PNG"
    assert 0 <= entry["oracle_solved"][0] <= 1
    with pytest.raises(subprocess.CalledProcessError):
        subprocess.run([sys.executable, "-m", "advplan.cli", "suite", "--scene", "no_such_scene", "--out", str(out)],
                       capture_output=True, check=True, timeout=60)


def test_a_goal_conditioned_loop_trains_and_plans_with_the_goal(tmp_path: Path) -> None:
    """LoopSettings.goal_conditioned through a quick approach scene: iteration 1's network reads
    the direction to the goal (width 9, key links ending in 'goal'), the loop plans with it, and the
    diagnosis encodes motions the way the network was trained."""
    settings = with_loop(suite.SuiteSettings.quick(), goal_conditioned=True)
    report = suite.run_suite(settings, tmp_path / "suite", ["panda_approach"], [0], progress=False)
    (entry,) = report["scenes"]
    network = advplan.DiscriminatorNetwork.load(str(tmp_path / "suite" / "panda_approach" / "seed_0" / "iteration_001" /
                                                    "weights.safetensors"))
    assert network.width == 9 and json.loads(network.metadata["key_links"])[-1] == "goal"
    last = entry["iterations"][-1]
    assert last["training"]["queries"] > 0 and 0 <= last["d_heldout_auc"] <= 1


def test_pooled_counts_queries_not_seeds() -> None:
    records = [{"s": 9, "q": 10}, {"s": 1, "q": 2}]
    pooled = runs.pooled(records, "s", "q")
    assert pooled["rate"] == pytest.approx(10 / 12) and pooled["per_seed"] == [0.9, 0.5]
    assert pooled["successes"] == 10 and pooled["queries"] == 12


def test_a_scene_with_a_start_of_the_wrong_size_is_refused() -> None:
    scene = dataclasses.replace(suite.SCENES["panda_box"], start=(0.0,) * 6)
    with pytest.raises(ValueError, match="start has 6 joints, the panda 7"):
        suite.SceneExperiment(scene, suite.SuiteSettings.quick(), "/nonexistent")


def test_the_ablation_table_reads_the_last_and_the_lowest_later_iteration() -> None:
    def rows(rates: list[float]) -> list[dict]:
        return [{"iteration": i, "training": {"rate": r}, "heldout": {"rate": r / 2}} for i, r in enumerate(rates)]

    summary = {"seeds": [0], "scenes": ["a", "b"], "wall_time_s": 1.0,
               "variants": [{"variant": "defaults", "scenes": {"a": rows([0.1, 0.2, 0.9, 0.8]), "b": rows([0.5, 1.0, 0.6, 0.7])}}]}
    table = suite.ablation_table(summary)
    assert "| defaults | 80, ≥ 80 (40) | 70, ≥ 60 (35) | 75.0 |" in table


def test_the_readme_and_docs_quote_the_committed_suite_tables() -> None:
    """The tables are the committed runs' own results.md rows, not copies typed by hand."""
    repo = Path(__file__).resolve().parents[2]
    readme, page = (repo / "README.md").read_text(), (repo / "docs" / "suite.md").read_text()
    reporting = (repo / "docs" / "results" / "suite" / "results.md").read_text()
    rows = [line for line in reporting.splitlines() if line.startswith("| ") and not line.startswith("| scene")]
    main = [row for row in rows if "| reporting |" in row]
    assert len(main) == len(suite.REPORTING) and len(rows) == 2 * len(suite.REPORTING)  # the results and the diagnosis
    for row in rows:
        assert row in page
    for row in main:
        assert row in readme
    ablation = (repo / "docs" / "results" / "suite-tuning" / "results.md").read_text()
    for line in ablation.splitlines():
        if line.startswith("| ") and not line.startswith("| variant"):
            assert line in page
    report = json.loads((repo / "docs" / "results" / "suite" / "results.json").read_text())
    assert [e["name"] for e in report["scenes"]] == suite.REPORTING and len(report["seeds"]) >= 3


def test_an_ablation_run_for_one_variant_keeps_the_suites_earlier_rows(tmp_path: Path) -> None:
    """The suite's rows hold their scenes' iterations, not a study's: running one variant more
    beside a committed ablation keeps them (it was refused as 'not an ablation row')."""
    earlier = {"variant": "first", "folder": "0", "wall_time_s": 5.0, "scenes": {"a": [{"iteration": 0}]}}
    runs.write_json(tmp_path / "results.json", {"seeds": [0], "variants": [earlier]})
    summary = runs.ablation_study(tmp_path, ["first", "second"], [0], ["second"],
                                  lambda index, name: {"variant": name, "folder": f"{index}", "scenes": {}},
                                  lambda s: "table\n")
    assert [row["variant"] for row in summary["variants"]] == ["first", "second"] and summary["variants"][0] == earlier
    runs.write_json(tmp_path / "results.json", {"seeds": [0], "variants": [{"variant": "broken"}]})
    with pytest.raises(runs.RunFolderError, match=r"variants\[0\] is not an ablation row"):
        runs.ablation_study(tmp_path, ["broken"], [0], [], lambda index, name: {}, lambda s: "")
