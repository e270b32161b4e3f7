"""What planning and inference keep in memory, and what they leave behind: the heap in use
(glibc's mallinfo2: bytes allocated and not freed, every thread's arenas) before, at its peak
during (sampled every 5 ms from another thread) and after each of: plan_many of 8 human-arm queries
on 2 threads with a discriminator term (edges drawn at 0.15 rad: the drawn-edge memo grows with the
tree), one such query through RrtStar.solve on the calling thread, DiscriminatorNetwork.forward of
100,000 inputs, and MotionEncoder.encode_key_point_prefixes of a 3,000-state motion. Scratch lives in the
plan's CostWorkspace (or the call), so "after" should be what the results themselves hold.

    python benchmarks/memory.py
"""

from __future__ import annotations

import ctypes
import threading
import time
from pathlib import Path

import numpy as np
import torch

import advplan
from _results import write
from advplan import discriminator as D


class MallInfo2(ctypes.Structure):
    _fields_ = [(name, ctypes.c_size_t) for name in ("arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks", "fsmblks",
                                                     "uordblks", "fordblks", "keepcost")]


LIBC = ctypes.CDLL("libc.so.6")
LIBC.mallinfo2.restype = MallInfo2


def heap_in_use() -> int:
    info = LIBC.mallinfo2()
    return info.uordblks + info.hblkhd  # small blocks in use + mmapped large ones


def measure(name: str, work) -> dict:
    before, peak, done = heap_in_use(), [0], threading.Event()

    def sample() -> None:
        while not done.is_set():
            peak[0] = max(peak[0], heap_in_use())
            time.sleep(0.005)

    sampler = threading.Thread(target=sample)
    sampler.start()
    started = time.perf_counter()
    result = work()
    seconds = time.perf_counter() - started
    done.set()
    sampler.join()
    del result
    after = heap_in_use()
    row = {"work": name, "seconds": seconds, "peak_mb": max(peak[0] - before, 0) / 1e6, "retained_mb": (after - before) / 1e6}
    print(f"{name:58s} {seconds:6.1f} s   peak +{row['peak_mb']:7.1f} MB   retained +{row['retained_mb']:6.1f} MB")
    return row


def main() -> None:
    torch.manual_seed(0)
    arm = advplan.human_arm()
    world = advplan.CollisionWorld(arm)
    encoder = advplan.MotionEncoder(arm, edge_step=0.15)
    weights = D.export_discriminator(D.Discriminator(), Path("/tmp/advplan-memory.safetensors"), key_links=encoder.key_links,
                                     edge_step=0.15)
    network = advplan.DiscriminatorNetwork.load(str(weights))
    cost = advplan.WeightedSumCost([(1.0, advplan.JointPathLength(7)), (5.0, advplan.DiscriminatorCost(encoder, network))])
    ends = np.random.default_rng(3).uniform(0.5 * arm.lower_limits, 0.5 * arm.upper_limits, (8, 2, 7))
    problems = [advplan.PlanningProblem(world, s, g, cost=cost) for s, g in ends]
    settings = advplan.RrtStarSettings(max_iterations=3000, seed=1, neighbour_rule="fixed_radius", neighbour_radius=1.5,
                                       k_rrt=3.4, max_neighbours=64)
    inputs = np.random.default_rng(0).normal(size=(100_000, 30, 6)).astype(np.float32)
    motion = np.cumsum(np.random.default_rng(1).normal(scale=0.01, size=(3000, 3, 3)), axis=0) + [[0, 0, 0], [0.3, 0, 0], [0.6, 0, 0]]
    rows = [
        measure("plan_many: 8 queries, 3,000 iterations, 2 threads", lambda: advplan.plan_many(problems, settings, threads=2)),
        measure("RrtStar.solve: 1 query, 3,000 iterations, this thread", lambda: advplan.RrtStar(settings).solve(problems[0])),
        measure("DiscriminatorNetwork.forward: 100,000 inputs", lambda: network.forward(inputs)),
        measure("MotionEncoder.encode_key_point_prefixes: 3,000 states",
            lambda: advplan.MotionEncoder.for_key_points(3).encode_key_point_prefixes(motion)),
    ]
    summary = {"retained_mb_max": max(r["retained_mb"] for r in rows)}
    print(f"most retained by any call: {summary['retained_mb_max']:.1f} MB → {write('memory', rows, summary)}")


if __name__ == "__main__":
    main()
