"""Arm motions from motion capture, the direction normalisation, retargeting and the quick human run."""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import advplan
from advplan import discriminator as D
from advplan import human_motion as H
from advplan import mocap
from advplan.experiments import human as X
from advplan.runs import RunFolderError


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def test_mean_direction_normalisation_puts_the_mean_hand_direction_on_z() -> None:
    rng = np.random.default_rng(3)
    plain = advplan.MotionEncoder.for_key_points(3, 30)
    normal = advplan.MotionEncoder.for_key_points(3, 30, "mean_direction")
    assert (plain.normalisation, normal.normalisation) == ("none", "mean_direction")
    motion = np.cumsum(rng.normal(0, 0.05, size=(12, 3, 3)), axis=0)
    m = normal.encode_key_points(motion).reshape(30, 2, 3)
    hand = m.sum(axis=1)
    mean = (hand / np.linalg.norm(hand, axis=1, keepdims=True)).mean(axis=0)
    np.testing.assert_allclose(mean / np.linalg.norm(mean), [0, 0, 1], atol=1e-9)
    # The same motion turned any way about its base encodes alike up to a turn about +Z: the z
    # components and the lengths in the xy plane do not change.
    turned = normal.encode_key_points(motion @ random_rotation(rng).T).reshape(30, 2, 3)
    np.testing.assert_allclose(turned[..., 2], m[..., 2], atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(turned[..., :2], axis=-1), np.linalg.norm(m[..., :2], axis=-1), atol=1e-9)
    # Without normalisation it is a plain rotation of the encoding.
    r = random_rotation(rng)
    np.testing.assert_allclose(plain.encode_key_points(motion @ r.T).reshape(30, 2, 3),
                               plain.encode_key_points(motion).reshape(30, 2, 3) @ r.T, atol=1e-9)
    with pytest.raises(ValueError, match="unknown normalisation 'sideways'"):
        advplan.MotionEncoder.for_key_points(3, 30, "sideways")


def test_a_network_trained_with_another_normalisation_is_refused(arm, tmp_path: Path) -> None:
    model = D.Discriminator(D.Architecture())
    path = D.export_discriminator(model, tmp_path / "d.safetensors", key_links=X.KEY_LINKS, normalisation="mean_direction")
    network = advplan.DiscriminatorNetwork.load(str(path))
    advplan.DiscriminatorCost(advplan.MotionEncoder(arm, X.KEY_LINKS, 30, "mean_direction"), network)
    with pytest.raises(ValueError, match="trained with normalisation 'mean_direction', the encoder uses 'none'"):
        advplan.DiscriminatorCost(advplan.MotionEncoder(arm, X.KEY_LINKS, 30), network)


def test_arms_from_amc_and_bvh_of_the_same_trial_agree(shared_data: Path) -> None:
    """Body frame, shoulder at the origin, left mirrored: the BVH (wrist rebuilt from the lost rwrist
    bone) and the original AMC give the same arms."""
    root = shared_data / "cmu-mocap"
    skeleton = mocap.read_asf(root / "asf-amc" / "09" / "09.asf")
    from_amc = H.amc_arms(skeleton, mocap.read_amc(root / "asf-amc" / "09" / "09_12.amc", skeleton))
    from_bvh = H.bvh_arms(mocap.read_bvh(root / "bvh" / "09" / "09_12.bvh"))
    for side in ("right", "left"):
        np.testing.assert_allclose(from_bvh[side], from_amc[side], atol=1e-5)
        assert np.all(from_amc[side][:, 0] == 0)  # the shoulder is the base
    # Walking: the arms hang down (z < 0) and, mirrored, both are right arms (wrist at y ≤ ~0).
    for side in ("right", "left"):
        assert np.median(from_amc[side][:, 2, 2]) < -0.4
        assert np.median(from_amc[side][:, 1, 1]) < 0.05


def test_the_t_pose_is_the_arm_at_zero(shared_data: Path) -> None:
    """Frame 0 of a cgspeed BVH is a T-pose: in the body frame the right arm and the mirrored left
    arm point along −y, as the human arm's zero configuration does."""
    motion = mocap.read_bvh(shared_data / "cmu-mocap" / "bvh" / "09" / "09_12.bvh")
    motion.frames = motion.frames[:2].copy()  # the T-pose and one frame (bvh_arms skips the first)
    motion.frames[1] = motion.frames[0]
    for side, points in H.bvh_arms(motion).items():
        direction = points[0, 2] / np.linalg.norm(points[0, 2])
        assert direction @ [0, -1, 0] > 0.99, side


def straight_arm(wrist: np.ndarray) -> np.ndarray:
    """Key points with the shoulder at 0, the elbow halfway to `wrist` (N, 3)."""
    return np.stack([np.zeros_like(wrist), wrist / 2, wrist], axis=1)


def test_velocity_splits() -> None:
    rate = 120.0
    settings = H.MotionSettings(speed_threshold=0.5, min_duration_s=0.3, max_duration_s=1.5, min_travel_m=0.1)
    still = np.tile([0.5, 0.0, 0.0], (120, 1))
    # 0.6 s at 1 m/s along y between two rests, then a 0.1 s twitch (too short).
    move = still[0] + np.linspace(0, 0.6, 72)[:, None] * [0, 1, 0]
    twitch = move[-1] + np.linspace(0, 0.1, 12)[:, None] * [0, 0, 1]
    wrist = np.concatenate([still, move, np.tile(move[-1], (120, 1)), twitch, np.tile(twitch[-1], (120, 1))])
    motions = H.split_by_speed(straight_arm(wrist), rate, settings)
    assert len(motions) == 1
    first, last = motions[0]
    assert abs(first - 120) <= 8 and abs(last - 191) <= 8
    # A 4 s stretch becomes three pieces of at most 1.5 s.
    circle = np.linspace(0, 4 * np.pi, 480)
    wrist = 0.3 * np.stack([np.cos(circle), np.sin(circle), np.zeros_like(circle)], axis=1)
    pieces = H.split_by_speed(straight_arm(wrist), rate, settings)
    assert len(pieces) == 3 and all(b - a <= 1.5 * rate for a, b in pieces)
    states = H.sample_states(straight_arm(wrist), *pieces[0], rate, 30)
    assert len(states) == (pieces[0][1] - pieces[0][0]) // 4 + 1 or len(states) == (pieces[0][1] - pieces[0][0]) // 4 + 2


def test_the_database_loads_into_a_cache_that_follows_inputs_and_settings(shared_data: Path, tmp_path: Path) -> None:
    database = tmp_path / "db"
    (database / "06").mkdir(parents=True)
    for trial in ("06_01", "06_02"):
        shutil.copy(shared_data / "cmu-mocap" / "bvh" / "06" / f"{trial}.bvh", database / "06")
    cache = tmp_path / "cache"
    first = H.load_arm_motions(database, cache_dir=cache, progress=False)
    assert len(first) > 0 and set(first.trials) <= {"06_01", "06_02"} and set(first.sides) == {"right", "left"}
    assert len(list(cache.glob("*.npz"))) == 1
    again = H.load_arm_motions(database, cache_dir=cache, progress=False)
    assert len(again) == len(first) and all(np.array_equal(a, b) for a, b in zip(first.points, again.points))
    H.load_arm_motions(database, H.MotionSettings(speed_threshold=0.8), cache_dir=cache, progress=False)
    assert len(list(cache.glob("*.npz"))) == 2
    os.utime(database / "06" / "06_01.bvh", ns=(1, 1))  # an input changed: rebuilt, not reused
    H.load_arm_motions(database, cache_dir=cache, progress=False)
    assert len(list(cache.glob("*.npz"))) == 3
    with pytest.raises(FileNotFoundError, match="no SS_TT.bvh or SS_TT.amc files found for subjects"):
        H.load_arm_motions(database, subjects=("07",), cache_dir="", progress=False)


def test_a_bad_file_in_the_database_names_file_and_line(tmp_path: Path, shared_data: Path) -> None:
    (tmp_path / "09").mkdir()
    text = (shared_data / "cmu-mocap" / "bvh" / "09" / "09_06.bvh").read_text().splitlines()
    text[200] = text[200].replace(" ", " nan ", 1)
    (tmp_path / "09" / "09_06.bvh").write_text("\n".join(text) + "\n")
    # The only trial cannot be read: an error, naming the file and the line.
    with pytest.raises(H.MocapDatabaseError, match=r"none of its 1 trial files could be read; the first: .*09_06\.bvh:201: "):
        H.load_arm_motions(tmp_path, cache_dir="", progress=False)


def test_a_corrupt_trial_among_good_ones_is_reported_and_skipped(tmp_path: Path, shared_data: Path) -> None:
    """A database with a truncated file and one that is not text: the good trials load (the same
    motions on one process or two), the bad ones are listed with their file and line and warned of."""
    database = tmp_path / "db"
    (database / "06").mkdir(parents=True)
    for trial in ("06_02", "06_03", "06_05"):
        shutil.copy(shared_data / "cmu-mocap" / "bvh" / "06" / f"{trial}.bvh", database / "06")
    text = (database / "06" / "06_03.bvh").read_text()
    (database / "06" / "06_03.bvh").write_text(text[: len(text) // 2].rsplit("\n", 1)[0] + "\n")
    (database / "06" / "06_04.bvh").write_bytes(b"HIERARCHY\n\xff\xfe")
    loaded = {}
    for workers in (1, 2):
        with pytest.warns(UserWarning, match="2 of 4 trial files could not be read and were skipped"):
            loaded[workers] = H.load_arm_motions(database, cache_dir="", progress=False, workers=workers)
    one, two = loaded[1], loaded[2]
    assert set(one.trials) == {"06_02", "06_05"}
    assert len(one.skipped) == 2
    assert "06_03.bvh:" in one.skipped[0] and "truncated" in one.skipped[0]
    assert "06_04.bvh:2: not a BVH text file" in one.skipped[1]
    assert one.trials == two.trials and one.skipped == two.skipped
    assert all(np.array_equal(a, b) for a, b in zip(one.points, two.points))
    with pytest.raises(ValueError, match="workers must be ≥ 1"):
        H.load_arm_motions(database, cache_dir="", progress=False, workers=0)
    for _ in range(2):  # built, then read from the cache: the list and the warning survive it
        with pytest.warns(UserWarning, match="2 of 4 trial files"):
            assert H.load_arm_motions(database, cache_dir=tmp_path / "cache", progress=False).skipped == one.skipped


def test_retargeting_reaches_the_scaled_elbow_and_wrist(shared_data: Path, tmp_path: Path) -> None:
    experiment = X.HumanExperiment(X.HumanSettings.quick(), shared_data / "cmu-mocap", tmp_path / "run")
    motions = H.load_arm_motions(shared_data / "cmu-mocap", subjects=("06",), cache_dir=tmp_path, progress=False)
    subset = motions.select(range(0, len(motions), max(1, len(motions) // 20)))
    experiment.settings.goal = "configuration"
    queries, kept, _ = experiment.queries(subset, seed=0)
    assert len(kept) >= 0.8 * len(subset)
    for query, i in zip(queries, kept):
        scaled = experiment.scaled(subset.points[i][[0, -1]])
        reached = advplan.human_arm().link_positions(query.start, X.KEY_LINKS)
        np.testing.assert_allclose(reached, scaled[0], atol=0.01)
        reached = advplan.human_arm().link_positions(query.goals[0], X.KEY_LINKS)
        np.testing.assert_allclose(reached, scaled[1], atol=0.01)
    # The RMSE of a motion against itself is 0; against a straight joint line, positive.
    human = experiment.scaled(subset.points[kept[0]])
    line = np.stack([queries[0].start, queries[0].goals[0]])
    elbow, hand = experiment.rmse(human, line)
    assert elbow > 0.005 and hand > 0.005  # a person's elbow and wrist leave the straight joint line
    planned = experiment.plan_key_points(line)
    assert experiment.rmse(planned, line) == pytest.approx((0.0, 0.0), abs=1e-9)
    # The plan's own motion moved by 3 cm sideways and 4 cm up: 5 cm at every resampled point.
    assert experiment.rmse(planned + np.array([0.03, 0.0, 0.04]), line) == pytest.approx((0.05, 0.05), abs=1e-9)


def test_head_manipulability_is_the_ellipsoids_reach_toward_the_head(shared_data: Path, tmp_path: Path) -> None:
    """Kim and Rosen's criterion |Jᵀu| against the wrist's velocity from finite differences of the
    forward kinematics: the largest rate, over unit joint velocities, at which the wrist approaches
    the head is |Jᵀu| (attained along Jᵀu), and no random unit joint velocity beats it."""
    experiment = X.HumanExperiment(X.HumanSettings.quick(), shared_data / "cmu-mocap", tmp_path)
    arm, rng = experiment.arm, np.random.default_rng(4)
    np.testing.assert_allclose(experiment.head - arm.link_positions(np.zeros(7), ["shoulder"])[0],
                               [0.0, 0.181172520845, 0.00609526854636 + X.HEAD_ABOVE_SHOULDER_CENTRE_M], atol=1e-12)
    for q in rng.uniform(-1.0, 1.0, (4, 7)):
        wrist = arm.link_positions(q, ["wrist"])[0]
        u = (experiment.head - wrist) / np.linalg.norm(experiment.head - wrist)

        def approach(direction: np.ndarray, q: np.ndarray = q, u: np.ndarray = u, h: float = 1e-6) -> float:
            ahead, behind = (arm.link_positions(q + s * h * direction, ["wrist"])[0] for s in (1, -1))
            return float(u @ (ahead - behind) / (2 * h))

        best = experiment.head_manipulability(q)
        along = arm.jacobian(q, "wrist")[:3].T @ u
        assert approach(along / np.linalg.norm(along)) == pytest.approx(best, rel=1e-6)
        directions = rng.normal(size=(200, 7))
        assert max(approach(d / np.linalg.norm(d)) for d in directions) <= best * (1 + 1e-6)


def test_swivel_angle_of_known_arms() -> None:
    shoulder, wrist = np.zeros(3), np.array([0.5, 0.0, 0.0])
    hanging, turned = np.array([0.25, 0.0, -0.1]), np.array([0.25, 0.1, 0.0])  # elbow below; turned a quarter about +x
    angles = X.swivel_angle(np.stack([np.stack([shoulder, e, wrist]) for e in (hanging, turned)]))
    np.testing.assert_allclose(np.degrees(angles), [0.0, 90.0], atol=1e-9)
    up = np.stack([np.zeros(3), np.array([0.0, 0.1, 0.2]), np.array([0.0, 0.0, 0.5])])  # vertical axis: +x is the zero
    assert np.degrees(X.swivel_angle(up)) == pytest.approx(90.0)
    assert np.degrees(X.wrap_angle(np.radians(350.0))) == pytest.approx(-10.0)


def test_hand_goal_sets_spread_the_swivel_and_never_hold_the_human_posture(shared_data: Path, tmp_path: Path) -> None:
    settings = X.HumanSettings.quick()
    experiment = X.HumanExperiment(settings, shared_data / "cmu-mocap", tmp_path / "run")
    motions = H.load_arm_motions(shared_data / "cmu-mocap", subjects=("06",), cache_dir=tmp_path, progress=False)
    subset = motions.select(range(0, len(motions), max(1, len(motions) // 10)))
    retargeted = experiment.queries(subset, seed=0)
    assert len(retargeted.kept) >= 0.8 * len(subset)
    arm = experiment.arm
    grid = 2 * np.pi * np.arange(settings.goal_set_size) / settings.goal_set_size - np.pi
    for query, i, human_goal in zip(*retargeted, strict=True):
        wrist = experiment.scaled(subset.points[i][[-1]])[0, 2]
        assert len(query.goals) >= settings.goal_set_size // 4
        points = np.stack([arm.link_positions(q, X.KEY_LINKS) for q in query.goals])
        np.testing.assert_allclose(points[:, 2], np.broadcast_to(wrist, points[:, 2].shape), atol=settings.retarget_tolerance)
        # Each goal's elbow sits at one of the grid's swivel angles, each angle at most once.
        angles = X.swivel_angle(points)
        nearest = np.argmin(np.abs(X.wrap_angle(angles[:, None] - grid[None])), axis=1)
        assert len(set(nearest)) == len(nearest)
        assert np.degrees(np.abs(X.wrap_angle(angles - grid[nearest]))).max() < 10
        assert np.linalg.norm(query.goals - human_goal, axis=1).min() > 1e-3  # the human's posture is not given away


def test_unseen_subjects_are_test_motions_only() -> None:
    trials = ["01_01", "01_02", "01_03", "05_01", "05_02", "06_01", "06_02", "06_03"]
    motions = H.ArmMotions([np.zeros((2, 3, 3))] * len(trials), trials, ["right"] * len(trials), [0] * len(trials),
                           [120.0] * len(trials), [""] * len(trials), H.MotionSettings())
    train, test = X.split_trials(motions, 1 / 3, seed=0, test_subjects=("6",))
    assert not {motions.subject(i) for i in train} & {"06"}
    assert {i for i in test if motions.subject(i) == "06"} == {5, 6, 7}
    assert {motions.subject(i) for i in test} >= {"01", "05", "06"}  # the others still hold out trials
    assert set(train) | set(test) == set(range(len(trials))) and not set(train) & set(test)


def test_quick_human_run(shared_data: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    env = dict(os.environ, XDG_CACHE_HOME=str(tmp_path / "cache"))
    subprocess.run([sys.executable, "-m", "advplan.cli", "human", "--quick", "--data", str(shared_data / "cmu-mocap"),
                    "--out", str(out), "--goal", "both"], check=True, capture_output=True, text=True, timeout=300, env=env)
    results = json.loads((out / "results.json").read_text())
    # Both goal modes: hand at the top level, configuration in its own folder, both under "modes".
    assert results["goal_mode"] == "hand" and set(results["modes"]) == {"hand", "configuration"}
    assert results["modes"]["configuration"] == json.loads((out / "configuration" / "results.json").read_text())
    assert results["modes"]["configuration"]["goal_mode"] == "configuration"
    assert "posture_network" not in results["modes"]["configuration"]["baselines"]
    assert (out / "results.md").read_text().count("Goal mode:") == 2
    assert [r["iteration"] for r in results["iterations"]] == [0, 1]
    for record in results["iterations"]:
        assert 0 <= record["rmse_elbow_m"] < 1 and 0 <= record["rmse_hand_m"] < 1
    assert results["baselines"]["straight_line"]["rmse_elbow_m"] >= 0
    assert results["test_queries"] > 0 and results["training_queries"] > 0
    for name in ("results.md", "rmse.png", "motions.png", "iteration_001/weights.safetensors", "iteration_001/test_paths.npz",
                 "posture.safetensors"):
        assert (out / name).is_file(), name
    assert "iteration 1" in (out / "results.md").read_text()
    # Hand goals: the posture network's choice is a baseline, and its goal costs steer iteration 1.
    assert results["baselines"]["posture_network"]["swivel_error_deg"] >= 0 and 0 <= results["posture_val_auc"] <= 1
    model, metadata = D.load_discriminator(out / "posture.safetensors")
    assert float(metadata["val_auc"]) == pytest.approx(results["posture_val_auc"])
    experiment = X.HumanExperiment(X.HumanSettings.quick(), shared_data / "cmu-mocap", out)
    goals = experiment.hand_goal_set(experiment.arm.link_positions(np.full(7, 0.3), ["wrist"])[0], seed=1)
    query = X.Query(np.zeros(7), goals)
    costs = experiment.posture_goal_costs(model)(query)
    assert costs.shape == (len(goals),) and np.isfinite(costs).all() and (costs >= 0).all() and np.ptp(costs) > 0


def test_perturbed_fakes_stay_within_the_limits_and_join_start_and_goal(shared_data: Path, tmp_path: Path) -> None:
    settings = X.HumanSettings.quick()
    settings.perturbed_fakes = 3
    experiment = X.HumanExperiment(settings, shared_data / "cmu-mocap", tmp_path / "run")
    arm = experiment.arm
    start, goal = np.zeros(arm.dof), np.clip(np.full(arm.dof, 0.8), arm.lower_limits, arm.upper_limits)
    paths = experiment.perturbed_paths([X.Query(start, goal[None])] * 2, seed=1)
    assert len(paths) == 6
    for path in paths:
        np.testing.assert_array_equal(path[0], start)
        np.testing.assert_array_equal(path[-1], goal)
        assert np.all(path >= arm.lower_limits) and np.all(path <= arm.upper_limits)
        assert np.linalg.norm(np.diff(path, axis=0), axis=1).max() <= settings.loop.planner["range"] + 1e-9
    again = experiment.perturbed_paths([X.Query(start, goal[None])] * 2, seed=1)
    assert all(np.array_equal(a, b) for a, b in zip(paths, again))


def test_a_run_does_not_resume_with_other_experiment_settings(shared_data: Path, tmp_path: Path) -> None:
    settings = X.HumanSettings.quick()
    settings.loop.iterations = 0
    X.HumanExperiment(settings, shared_data / "cmu-mocap", tmp_path / "run", cache_dir=tmp_path).run(progress=False)
    settings.normalisation = "mean_direction"
    with pytest.raises(ValueError, match="started with other experiment"):
        X.HumanExperiment(settings, shared_data / "cmu-mocap", tmp_path / "run", cache_dir=tmp_path).run(resume=True,
                                                                                                        progress=False)


def test_a_study_over_seeds_gives_mean_and_sd_and_each_seed_its_own_split(shared_data: Path, tmp_path: Path) -> None:
    settings = X.HumanSettings.quick()
    study = X.run_study(settings, shared_data / "cmu-mocap", tmp_path / "study", [0, 1], progress=False, cache_dir=tmp_path)
    runs = [json.loads((tmp_path / "study" / f"seed_{s}" / "results.json").read_text()) for s in (0, 1)]
    assert study["seeds"] == [0, 1] and (tmp_path / "study" / "rmse.png").is_file()
    last = study["iterations"][-1]
    values = [r["iterations"][-1]["rmse_elbow_m"] for r in runs]
    assert last["rmse_elbow_m"] == pytest.approx(np.mean(values))
    assert last["rmse_elbow_sd_m"] == pytest.approx(np.std(values, ddof=1)) and "d_heldout_auc" in last
    assert set(study["baselines"]) >= {"straight_line", "naive", "oracle", "elbow_low", "head_manipulability",
                                       "nearest_demonstrations"}
    assert study["baselines"]["naive"]["rmse_elbow_m"] == pytest.approx(study["iterations"][0]["rmse_elbow_m"])
    assert runs[0]["test_queries"] != runs[1]["test_queries"] or runs[0]["iterations"] != runs[1]["iterations"]
    # A finished study resumes without planning again, to the same summary.
    again = X.run_study(settings, shared_data / "cmu-mocap", tmp_path / "study", [0, 1], resume=True, progress=False,
                        cache_dir=tmp_path)
    assert again["iterations"] == study["iterations"]


def test_an_ablation_runs_its_variants_apart_and_shows_them_together(shared_data: Path, tmp_path: Path) -> None:
    settings = X.HumanSettings.quick()
    settings.loop.iterations = 2
    out, database, ensemble = tmp_path / "ablation", shared_data / "cmu-mocap", "+ the mean φ of the last 3 iterations' networks"
    X.run_ablation(settings, database, out, [0], variants=["defaults", ensemble], progress=False)
    summary = X.run_ablation(settings, database, out, [0], variants=["+ weight decay 1e-3 on D"], progress=False)
    assert [row["variant"] for row in summary["variants"]] == ["defaults", ensemble, "+ weight decay 1e-3 on D"]
    assert (out / "results.md").read_text().count("| + ") == 2
    defaults, mean_of_three, _ = ([{k: v for k, v in r.items() if "seconds" not in k} for r in row["iterations"]]
                                  for row in summary["variants"])
    # The mean of the last networks is the newest alone until a second network exists.
    assert defaults[:2] == mean_of_three[:2]
    assert defaults[2]["rmse_elbow_m"] != mean_of_three[2]["rmse_elbow_m"]
    with pytest.raises(ValueError, match="unknown ablation variants"):
        X.run_ablation(settings, database, out, [0], variants=["no such remedy"], progress=False)
    # A results.json that is not an ablation's is named, not read past.
    (out / "results.json").write_text(json.dumps({"seeds": [0], "variants": [{"variant": "defaults"}]}))
    with pytest.raises(RunFolderError, match=r"results\.json: variants\[0\] is not an ablation row"):
        X.run_ablation(settings, database, out, [0], variants=[], progress=False)


def test_the_posture_network_learns_a_posture_rule_from_examples(shared_data: Path, tmp_path: Path) -> None:
    """People of a made-up kind always end with the elbow at the swivel angle nearest +60° that the
    arm can take. Trained on such examples against the goal sets, the network's goal costs must pick
    that posture for wrist goals it has not seen, where the nearest goal in joint space rarely is it."""
    settings = dataclasses.replace(X.HumanSettings.quick(), posture_training=dataclasses.replace(
        X.HumanSettings().posture_training, epochs=150))
    experiment = X.HumanExperiment(settings, shared_data / "cmu-mocap", tmp_path / "run")
    arm, rng = experiment.arm, np.random.default_rng(4)

    def made_up_people(count: int, seed: int) -> X.Retargeted:
        queries, goals = [], []
        while len(queries) < count:
            start = rng.uniform(arm.lower_limits, arm.upper_limits) * np.r_[np.ones(4), np.zeros(3)]
            wrist = arm.link_positions(rng.uniform(arm.lower_limits, arm.upper_limits) * np.r_[np.ones(4), np.zeros(3)],
                                       ["wrist"])[0]
            goal_set = experiment.hand_goal_set(wrist, seed + len(queries))
            if len(goal_set) < 4 or not experiment.world.is_valid(start):
                continue
            swivel = X.swivel_angle(np.stack([arm.link_positions(g, X.KEY_LINKS) for g in goal_set]))
            queries.append(X.Query(start, goal_set))
            goals.append(goal_set[np.argmin(np.abs(X.wrap_angle(swivel - np.radians(60))))])
        return X.Retargeted(queries, list(range(count)), goals)

    model, auc = experiment.posture_network(made_up_people(120, 0), tmp_path / "posture.safetensors")
    assert auc > 0.6  # the chosen posture is also among its set's: real and fake overlap by construction
    costs = experiment.posture_goal_costs(model)
    unseen = made_up_people(30, 10_000)

    def swivel_error(goal: np.ndarray, rule: np.ndarray) -> float:
        points = np.stack([arm.link_positions(q, X.KEY_LINKS) for q in (goal, rule)])
        return float(np.degrees(np.abs(X.wrap_angle(np.diff(X.swivel_angle(points)))[0])))

    # Within one step of the goal set's grid (22.5°) of the rule's posture:
    picked = [swivel_error(q.goals[np.argmin(costs(q))], g) <= 23 for q, g in zip(unseen.queries, unseen.human_goals)]
    nearest = [swivel_error(X.nearest_goal(q), g) <= 23 for q, g in zip(unseen.queries, unseen.human_goals)]
    assert np.mean(picked) >= 0.7 and np.mean(nearest) <= 0.4, (np.mean(picked), np.mean(nearest))
    # Read back from its file when a run resumes: the same network.
    again, _ = experiment.posture_network(unseen, tmp_path / "posture.safetensors")
    np.testing.assert_array_equal(costs(unseen.queries[0]), experiment.posture_goal_costs(again)(unseen.queries[0]))


def test_baselines_are_kept_per_method_with_their_test_groups_inside() -> None:
    """Runs list a baseline's figures per test group inside the method (as an iteration's record does),
    so that the group tables show the baselines; runs written the other way round are read the same."""
    figures = {"rmse_elbow_m": 0.05, "swivel_error_deg": 20.0}
    old = {"straight_line": figures, "heldout_trials": {"straight_line": {**figures, "swivel_error_deg": 25.0}},
           "unseen_subjects": {"straight_line": {**figures, "swivel_error_deg": 15.0}}}
    new = X.by_method(old)
    assert new == {"straight_line": {**figures, "heldout_trials": {**figures, "swivel_error_deg": 25.0},
                                     "unseen_subjects": {**figures, "swivel_error_deg": 15.0}}}
    assert X.by_method(new) == new
    summary = {"iterations": [{"iteration": 0, "plan_seconds": 1.0}], "baselines": new, "settings": {"normalisation": "none"}, "motions": 1,
               "trials": 1, "training_motions": 1, "demonstration_samples": 1, "training_queries": 1, "test_queries": 2,
               "wall_time_s": 1.0, "test_groups": {"all": 2, "heldout_trials": 1, "unseen_subjects": 1}, "test_subjects": ["06"]}
    text = X.table(summary)
    assert text.count("| straight joint line (to the nearest goal) | 0.050") == 3
    assert "| 25.0 |" in text and "| 15.0 |" in text
