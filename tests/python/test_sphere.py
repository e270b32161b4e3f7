"""The adversarial loop through the quick sphere experiment: files, resume after kill -9."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import with_ctrl_c

TIMING = ("seconds", "wall_time", "plan_s", "train_s", "_s")


def run_cli(*args: str, timeout: float = 300, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "advplan.cli", *args], capture_output=True, text=True, timeout=timeout,
                          check=True, env=env)


def without_timings(iterations: list[dict]) -> list[dict]:
    return [{k: v for k, v in record.items() if not any(k.endswith(t) for t in TIMING)} for record in iterations]


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("sphere") / "run"
    run_cli("sphere", "--quick", "--out", str(out))
    return out


def test_quick_run_writes_the_run_folder(quick_run: Path) -> None:
    results = json.loads((quick_run / "results.json").read_text())
    assert [r["iteration"] for r in results["iterations"]] == [0, 1]
    for record in results["iterations"]:
        assert 0 <= record["success_rate"] <= 1 and 0 <= record["heldout_success_rate"] <= 1
    assert "val_accuracy" in results["iterations"][1] and results["wall_time_s"] > 0
    assert (quick_run / "iteration_001" / "weights.safetensors").is_file()
    assert (quick_run / "iteration_000" / "paths.npz").is_file()
    assert "| 0 (naive) |" in (quick_run / "results.md").read_text()
    assert (quick_run / "success.png").read_bytes()[:4] == b"\x89PNG"
    settings = json.loads((quick_run / "settings.json").read_text())
    assert settings["version"] and settings["settings"]["iterations"] == 1
    with pytest.raises(subprocess.CalledProcessError):  # a finished run is not overwritten
        run_cli("sphere", "--quick", "--out", str(quick_run))


def test_resume_after_kill_equals_an_uninterrupted_run(quick_run: Path, tmp_path: Path) -> None:
    out = tmp_path / "killed"
    process = subprocess.Popen([sys.executable, "-m", "advplan.cli", "sphere", "--quick", "--out", str(out)],
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    # The loop records the wall time last, after the iteration's metrics and results: waiting for
    # the metrics alone, a kill on a busy machine could land before it.
    while not (out / "wall_time.json").exists():
        assert process.poll() is None, "the run ended before it could be killed"
        assert time.time() < deadline
        time.sleep(0.02)
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    assert not (out / "iteration_001").exists(), "killed too late to test resuming"
    assert (out / "iteration_000" / "metrics.json").is_file()
    spent = json.loads((out / "wall_time.json").read_text())["seconds"]  # recorded after iteration 0
    run_cli("sphere", "--quick", "--out", str(out), "--resume")
    summary = json.loads((out / "results.json").read_text())
    resumed = summary["iterations"]
    uninterrupted = json.loads((quick_run / "results.json").read_text())["iterations"]
    assert without_timings(resumed) == without_timings(uninterrupted)
    # The wall time counts the killed invocation's part too: both iterations' planning and training.
    assert summary["wall_time_s"] > spent > resumed[0]["plan_seconds"]
    assert summary["wall_time_s"] > sum(r.get("plan_seconds", 0) + r.get("train_seconds", 0) for r in resumed)


def test_ctrl_c_stops_a_run_at_once_and_resume_equals_an_uninterrupted_run(quick_run: Path, tmp_path: Path) -> None:
    """SIGINT while iteration 1 plans: the plan stops, the command says how to go on and exits 130,
    and --resume gives the uninterrupted run's results."""
    out = tmp_path / "interrupted"
    process = subprocess.Popen(with_ctrl_c(["-m", "advplan.cli", "sphere", "--quick", "--out", str(out)]),
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while not (out / "wall_time.json").exists():  # iteration 0 is complete
        assert process.poll() is None, "the run ended before it could be interrupted"
        assert time.time() < deadline
        time.sleep(0.02)
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130, err
    assert "interrupted" in err and "--resume" in err and "Traceback" not in err
    assert (out / "iteration_000" / "metrics.json").is_file() and not (out / "iteration_001").exists()
    run_cli("sphere", "--quick", "--out", str(out), "--resume")
    resumed = json.loads((out / "results.json").read_text())["iterations"]
    uninterrupted = json.loads((quick_run / "results.json").read_text())["iterations"]
    assert without_timings(resumed) == without_timings(uninterrupted)


def test_ray_gives_the_same_results_as_local_threads(quick_run: Path, tmp_path: Path) -> None:
    import ray

    from advplan.experiments.sphere import SphereExperiment, SphereSettings

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        SphereExperiment(SphereSettings.quick(), tmp_path / "ray").run(progress=False, ray_address="local")
    finally:
        ray.shutdown()
    on_ray = json.loads((tmp_path / "ray" / "results.json").read_text())["iterations"]
    local = json.loads((quick_run / "results.json").read_text())["iterations"]
    assert without_timings(on_ray) == without_timings(local)
    from advplan.runs import load_paths

    for iteration in ("iteration_000", "iteration_001"):
        for a, b in zip(load_paths(tmp_path / "ray" / iteration / "paths.npz"), load_paths(quick_run / iteration / "paths.npz")):
            np.testing.assert_array_equal(a, b)


class WorldThatKillsItsFirstWorker:
    """The sphere experiment's free world, except that the first Ray worker to build it dies
    (SIGKILL, as the kernel's out-of-memory killer would) while its chunk of queries plans."""

    def __init__(self, marker: Path, build) -> None:
        self.marker, self.build = marker, build

    def __call__(self):
        if not self.marker.exists():
            self.marker.write_text(str(os.getpid()))
            os.kill(os.getpid(), signal.SIGKILL)
        return self.build()


def assert_same_run(a: Path, b: Path) -> None:
    from advplan.runs import load_paths

    assert without_timings(json.loads((a / "results.json").read_text())["iterations"]) == \
        without_timings(json.loads((b / "results.json").read_text())["iterations"])
    for iteration in ("iteration_000", "iteration_001"):
        for x, y in zip(load_paths(a / iteration / "paths.npz"), load_paths(b / iteration / "paths.npz"), strict=True):
            np.testing.assert_array_equal(x, y)


def test_a_ray_worker_killed_while_planning_is_retried_and_changes_nothing(quick_run: Path, tmp_path: Path,
                                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    import ray
    import ray.cloudpickle

    from advplan.experiments import sphere

    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers cannot import this test file
    marker = tmp_path / "killed"
    experiment = sphere.SphereExperiment(sphere.SphereSettings.quick(), tmp_path / "ray")
    monkeypatch.setattr(sphere, "free_world", WorldThatKillsItsFirstWorker(marker, sphere.free_world))  # what the workers build
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        experiment.run(progress=False, ray_address="local")
    finally:
        ray.shutdown()
    assert marker.exists(), "no worker was killed"
    assert_same_run(tmp_path / "ray", quick_run)


def test_a_run_whose_ray_cluster_goes_away_stops_clearly_and_resumes_to_the_same_results(quick_run: Path,
                                                                                        tmp_path: Path) -> None:
    import socket

    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    ray_cli = str(Path(sys.executable).parent / "ray")
    env = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0"}
    subprocess.run([ray_cli, "start", "--head", f"--port={port}", "--num-cpus=2", "--include-dashboard=false"], check=True,
                   capture_output=True, env=env, timeout=120)
    out = tmp_path / "run"
    try:
        process = subprocess.Popen([sys.executable, "-m", "advplan.cli", "sphere", "--quick", "--out", str(out), "--ray",
                                    f"127.0.0.1:{port}"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        deadline = time.time() + 240
        while not (out / "iteration_000" / "metrics.json").exists():  # the naive iteration has landed
            assert process.poll() is None, process.communicate()
            assert time.time() < deadline
            time.sleep(0.2)
    finally:
        subprocess.run([ray_cli, "stop", "--force"], check=False, capture_output=True, env=env, timeout=120)
    _, stderr = process.communicate(timeout=300)
    assert process.returncode != 0
    assert "rerun with --resume" in stderr, stderr[-3000:]
    assert not (out / "iteration_001").exists()
    run_cli("sphere", "--quick", "--out", str(out), "--resume")  # on this machine's threads
    assert_same_run(out, quick_run)


def test_a_second_run_is_bit_identical_even_where_the_libraries_pick_other_kernels(quick_run: Path,
                                                                                  tmp_path: Path) -> None:
    """The same seed twice, the second time with MKL and oneDNN told to use other instruction sets
    and another OpenMP thread count (what another CPU would make them do): the same numbers, the
    same networks, the same paths, bit for bit."""
    env = dict(os.environ, MKL_ENABLE_INSTRUCTIONS="SSE4_2", ONEDNN_MAX_CPU_ISA="SSE41", OMP_NUM_THREADS="2")
    out = tmp_path / "again"
    run_cli("sphere", "--quick", "--out", str(out), env=env)
    again = json.loads((out / "results.json").read_text())["iterations"]
    first = json.loads((quick_run / "results.json").read_text())["iterations"]
    assert without_timings(again) == without_timings(first)
    from safetensors.numpy import load_file

    weights = "iteration_001/weights.safetensors"  # (the header's key order varies: compare the tensors)
    a, b = load_file(out / weights), load_file(quick_run / weights)
    assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
    from advplan.runs import load_paths

    for iteration in ("iteration_000", "iteration_001"):
        for a, b in zip(load_paths(out / iteration / "paths.npz"), load_paths(quick_run / iteration / "paths.npz"),
                        strict=True):
            np.testing.assert_array_equal(a, b)


def test_aggregate_gives_mean_and_sd_over_seeds() -> None:
    from advplan.runs import aggregate

    runs = [[{"iteration": 0, "success_rate": 0.2}, {"iteration": 1, "success_rate": 0.6, "val_auc": 0.7}],
            [{"iteration": 0, "success_rate": 0.4}, {"iteration": 1, "success_rate": 1.0, "val_auc": 0.9}]]
    rows = aggregate(runs, ("success_rate", "val_auc"))
    assert rows[0]["success_rate"] == pytest.approx(0.3) and rows[0]["success_rate_sd"] == pytest.approx(np.std([0.2, 0.4], ddof=1))
    assert rows[1]["val_auc"] == pytest.approx(0.8) and rows[1]["success_rate_runs"] == [0.6, 1.0]
    assert "val_auc" not in rows[0]


@pytest.mark.parametrize(("args", "message"), [
    (["--sphere", "0.3,0,0.2,0.1"], "--sphere and --goal-line go together"),
    (["--sphere", "0.3,0,0.2", "--goal-line", "0.5,0,0,0.5,0.1,0.1"], "--sphere takes 4 comma-separated numbers"),
    (["--sphere", "0.3,0,0.2,-1", "--goal-line", "0.5,0,0,0.5,0.1,0.1"], "the radius must be positive"),
    (["--placement", "nowhere"], "unknown placement 'nowhere'"),
    (["--seeds", "0"], "--seeds must be ≥ 1"),
])
def test_sphere_command_line_refuses_bad_scenes(args: list[str], message: str, tmp_path: Path) -> None:
    result = subprocess.run([sys.executable, "-m", "advplan.cli", "sphere", "--quick", "--out", str(tmp_path / "x"), *args],
                            capture_output=True, text=True, timeout=120, check=False)
    assert result.returncode != 0 and message in result.stderr


def test_learning_beats_naive_planning_over_several_seeds(tmp_path: Path) -> None:
    """The quick scene, three seeds, the loop's default remedies: the last iteration avoids the
    invisible sphere more often than naive planning, on average over the seeds and in most seeds."""
    from advplan.experiments.sphere import PLACEMENTS, SphereSettings, run_study

    settings = SphereSettings.quick()  # one adversarial iteration
    study = run_study(settings, tmp_path / "study", {"default": PLACEMENTS["default"]}, [0, 1, 2], progress=False)
    naive, learned = study["iterations"][0], study["iterations"][-1]
    assert learned["success_rate"] > naive["success_rate"] + 0.1
    assert sum(b > a for a, b in zip(naive["success_rate_runs"], learned["success_rate_runs"], strict=True)) >= 2
    placement = json.loads((tmp_path / "study" / "results.json").read_text())["placements"][0]
    assert placement["name"] == "default" and {"success_rate_sd", "heldout_success_rate_sd"} <= set(placement["iterations"][1])


def test_the_readme_and_docs_quote_the_committed_study_pooled() -> None:
    """docs/sphere.md's tables are the committed results.md's rows, and the figures the README's
    summary quotes are the pooled rates of the committed JSON (successes / plans over the seeds)."""
    repo = Path(__file__).resolve().parents[2]
    readme, page = (repo / "README.md").read_text(), (repo / "docs" / "sphere.md").read_text()
    table = (repo / "docs" / "results" / "sphere" / "results.md").read_text()
    rows = [line for line in table.splitlines() if line.startswith("| ") and not line.startswith("| iteration")]
    assert len(rows) == 22 and all(row in page for row in rows)
    study = json.loads((repo / "docs" / "results" / "sphere" / "results.json").read_text())
    later = [row for p in study["placements"] for row in p["iterations"][1:]]
    assert all(len(p["heldout_queries"]) == len(study["seeds"]) for p in study["placements"])  # counts per seed
    train = [100 * r["success_pooled"]["rate"] for r in later]
    held = [100 * r["heldout_success_pooled"]["rate"] for r in later]
    assert f"to {min(train):.1f}–{max(train):.1f} % at every" in readme
    assert f"held-out queries {min(held):.1f}–{max(held):.0f} %" in readme
