"""How fast a plan stops when asked, and what asking costs. A 60 s plan on the human arm (free
space, RRT* improving until stopped; and with a discriminator term, whose iterations are the
slowest) is stopped after 1 s, by a StopToken from another thread and by SIGINT (Ctrl-C) from
another process, through RrtStar.solve, plan_many (2 threads, 4 queries) and ompl_plan; the
latency is from the request to the call's return (to the KeyboardInterrupt, for SIGINT), median
and worst of the trials. Beside it, iterations per second of a 3,000-iteration plan with and
without a token, alternately (the stop condition is polled once per iteration; from Python it
always is, for Ctrl-C, so this is the token's share of the cost).

    python benchmarks/stopping.py [--trials N]
"""

from __future__ import annotations

import argparse
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np

import advplan
from _results import write

HERE = Path(__file__).resolve().parent

SETUP = """
import numpy as np, advplan
from advplan import discriminator as D

def problems(learned: bool, queries: int):
    arm = advplan.human_arm()
    world = advplan.CollisionWorld(arm)
    cost = None
    if learned:
        encoder = advplan.MotionEncoder(arm)
        path = D.export_discriminator(D.Discriminator(), "/tmp/advplan-stopping.safetensors", key_links=encoder.key_links)
        term = advplan.DiscriminatorCost(encoder, advplan.DiscriminatorNetwork.load(str(path)))
        cost = advplan.WeightedSumCost([(1.0, advplan.JointPathLength(arm.dof)), (5.0, term)])
    rng = np.random.default_rng(3)
    ends = rng.uniform(0.5 * arm.lower_limits, 0.5 * arm.upper_limits, (queries, 2, arm.dof))
    return [advplan.PlanningProblem(world, s, g, cost=cost) for s, g in ends]

SETTINGS = advplan.RrtStarSettings(max_iterations=10**9, max_time_s=60.0, seed=1)
CALLS = {
    "solve": lambda ps, stop=None: advplan.RrtStar(SETTINGS).solve(ps[0], stop=stop),
    "plan_many": lambda ps, stop=None: advplan.plan_many(ps, SETTINGS, threads=2, stop=stop),
    "ompl_plan": lambda ps, stop=None: advplan.ompl_plan(ps[0], SETTINGS, stop=stop),
}
"""
namespace: dict = {}
exec(SETUP, namespace)  # noqa: S102 - the same set-up in this process and in the interrupted ones


def token_latency(call: str, learned: bool) -> float:
    problems = namespace["problems"](learned, 4)
    token = advplan.StopToken()
    asked: list[float] = []

    def ask() -> None:
        asked.append(time.perf_counter())
        token.stop()

    timer = threading.Timer(1.0, ask)
    timer.start()
    namespace["CALLS"][call](problems, token)
    done = time.perf_counter()
    timer.join()
    return done - asked[0]


def signal_latency(call: str, learned: bool) -> float:
    script = SETUP + textwrap.dedent(f"""
        import sys, time
        ps = problems({learned}, 4)
        print("planning", flush=True)
        try:
            CALLS[{call!r}](ps)
        except KeyboardInterrupt:
            print(time.perf_counter(), flush=True)
        """)
    child = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    assert child.stdout.readline().strip() == "planning"
    time.sleep(1.0)
    sent = time.perf_counter()  # perf_counter is CLOCK_MONOTONIC: the same clock in both processes
    child.send_signal(signal.SIGINT)
    out, _ = child.communicate(timeout=120)
    if child.returncode != 0 or not out.strip():
        raise SystemExit(f"{call}: the interrupted plan did not raise KeyboardInterrupt (exit {child.returncode})")
    return float(out.strip()) - sent


def polling_overhead(learned: bool) -> dict[str, float]:
    problem = namespace["problems"](learned, 1)[0]
    settings = advplan.RrtStarSettings(max_iterations=3000, seed=1)
    best = {"without": 0.0, "with": 0.0}
    for _ in range(3):
        for key, stop in (("without", None), ("with", advplan.StopToken())):
            started = time.perf_counter()
            result = advplan.RrtStar(settings).solve(problem, stop=stop)
            best[key] = max(best[key], result.stats.iterations / (time.perf_counter() - started))
    return {"iterations_per_s": best["without"], "iterations_per_s_with_token": best["with"],
            "ratio": best["with"] / best["without"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--trials", type=int, default=3)
    args = parser.parse_args()
    rows = []
    for learned in (False, True):
        cost = "length + 5 · discriminator" if learned else "path length"
        for call in ("solve", "plan_many", "ompl_plan"):
            if learned and call == "ompl_plan":
                continue  # the OMPL baseline plans path length only
            for how, measure in (("StopToken", token_latency), ("SIGINT", signal_latency)):
                latencies = [measure(call, learned) for _ in range(args.trials)]
                row = {"cost": cost, "call": call, "stopped_by": how, "median_ms": 1e3 * float(np.median(latencies)),
                       "worst_ms": 1e3 * max(latencies), "trials": args.trials}
                rows.append(row)
                print(f"{cost:28s} {call:10s} {how:10s} median {row['median_ms']:7.1f} ms, worst {row['worst_ms']:7.1f} ms")
        overhead = polling_overhead(learned)
        rows.append({"cost": cost, "call": "solve", "polling": overhead})
        print(f"{cost:28s} iterations/s without a token {overhead['iterations_per_s']:8.0f}, with "
              f"{overhead['iterations_per_s_with_token']:8.0f} ({overhead['ratio']:.3f}×)")
    worst = max(r["worst_ms"] for r in rows if "worst_ms" in r)
    summary = {"worst_latency_ms": worst, "target_ms": 200}
    print(f"worst latency {worst:.1f} ms (target ≤ 200 ms) → {write('stopping', rows, summary)}")


if __name__ == "__main__":
    main()
