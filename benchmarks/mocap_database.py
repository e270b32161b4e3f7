"""Loading a whole CMU-sized database: the shared subset linked under many subject numbers (a
stand-in for the ≈ 2,600 trials of the full database; same files, so the same parsing work per
trial), with one truncated file among them. Cold (empty cache) and warm (cached) load times, trials
per second, peak memory of the loading process and of its largest worker, and the skipped files.
Each load runs in a fresh interpreter; the operating system's file cache is warm for both.

    python benchmarks/mocap_database.py [--copies 23] [--workers N] [--single]
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _results import write

SUBSET = Path(__file__).resolve().parents[2] / "shared" / "data" / "cmu-mocap"

#: Run in a child: one load, its time and the peak memory of the process and of its largest worker.
LOAD = r"""
import json, resource, sys, time, warnings
from advplan import human_motion as H
database, cache, workers = sys.argv[1], sys.argv[2], int(sys.argv[3])
start = time.perf_counter()
with warnings.catch_warnings(record=True):
    warnings.simplefilter("always")
    motions = H.load_arm_motions(database, cache_dir=cache, progress=False, workers=workers or None)
seconds = time.perf_counter() - start
print(json.dumps({"seconds": seconds, "motions": len(motions), "trials": len(set(motions.trials)),
                  "skipped": motions.skipped,
                  "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                  "peak_worker_rss_mb": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024}))
"""


def stand_in(root: Path, copies: int) -> int:
    """The subset's trial files linked under `copies` subject numbers each (subject SS of copy k
    becomes k·1000 + SS; ASF skeletons and the trial index follow), plus one truncated BVH.
    Returns the number of trials (a trial held as both BVH and AMC counts once, as the loader reads one)."""
    from advplan.human_motion import trial_files

    rows = list(csv.DictReader((SUBSET / "index" / "cmu_trial_index.csv").open(newline="", encoding="utf-8")))
    for k in range(1, copies + 1):
        for file in sorted(SUBSET.rglob("*")):
            if file.suffix not in (".bvh", ".amc", ".asf"):
                continue
            subject, _, rest = file.stem.partition("_")
            renamed = f"{k * 1000 + int(subject)}" + (f"_{rest}" if rest else "")
            target = root / f"copy_{k}" / file.parent.relative_to(SUBSET) / f"{renamed}{file.suffix}"
            target.parent.mkdir(parents=True, exist_ok=True)
            target.symlink_to(file)
    with (root / "cmu_trial_index.csv").open("w", newline="", encoding="utf-8") as handle:
        out = csv.DictWriter(handle, fieldnames=list(rows[0]))
        out.writeheader()
        for k in range(1, copies + 1):
            for row in rows:
                out.writerow({**row, "Subject": str(k * 1000 + int(row["Subject"]))})
    good = next(iter(sorted(SUBSET.rglob("*.bvh"))))
    text = good.read_text()
    (root / "99999_01.bvh").write_text(text[: len(text) // 3].rsplit("\n", 1)[0] + "\n1.0 2.0\n")
    return len(trial_files(root))


def load(database: Path, cache: Path, workers: int) -> dict:
    """One load in a fresh interpreter: its figures, with process_s the whole process (start and imports too)."""
    start = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", LOAD, str(database), str(cache), str(workers)], check=True,
                         capture_output=True, text=True)
    return {**json.loads(out.stdout.strip().splitlines()[-1]), "process_s": time.perf_counter() - start}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--copies", type=int, default=23, help="subject numbers per subset subject (23: 2,048 trials)")
    parser.add_argument("--workers", type=int, default=0, help="parsing processes (0: one per core)")
    parser.add_argument("--single", action="store_true", help="also a cold load on one process, for the ratio")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="advplan-mocap-") as folder:
        root = Path(folder)
        files = stand_in(root / "database", args.copies)
        print(f"stand-in: {files} trials ({args.copies} copies of the subset, one truncated), "
              f"{len(os.sched_getaffinity(0))} cores")
        runs = [("cold", args.workers, root / "cache"), ("warm", args.workers, root / "cache")]
        if args.single:
            runs.append(("cold, one process", 1, root / "cache_single"))
        rows = []
        for name, workers, cache in runs:
            result = load(root / "database", cache, workers)
            row = {"load": name, "workers": workers or len(os.sched_getaffinity(0)), **result,
                   "trials_per_s": files / result["seconds"], "skipped": len(result["skipped"]),
                   "skipped_files": result["skipped"]}
            rows.append(row)
            print(f"{name:18s} {row['seconds']:7.2f} s ({row['process_s']:.1f} s with the interpreter's start)  {row['trials_per_s']:7.1f} trials/s  {row['motions']} motions from "
                  f"{row['trials']} trials, {row['skipped']} skipped  peak memory {row['peak_rss_mb']:.0f} MB "
                  f"(largest worker {row['peak_worker_rss_mb']:.0f} MB)")
        print("skipped (cold load):", *rows[0]["skipped_files"], sep="\n  ")
        summary = {"trials": files, "cold_s": rows[0]["seconds"], "warm_s": rows[1]["seconds"],
                   "warm_process_s": rows[1]["process_s"],
                   "cold_trials_per_s": rows[0]["trials_per_s"], "peak_rss_mb": rows[0]["peak_rss_mb"],
                   "peak_worker_rss_mb": rows[0]["peak_worker_rss_mb"], "skipped": rows[0]["skipped"],
                   "targets": {"cold_s": 120, "warm_s": 2}}
        if args.single:
            summary["parallel_speedup"] = rows[2]["seconds"] / rows[0]["seconds"]
            print(f"parallel speed-up over one process: {summary['parallel_speedup']:.2f}×")
    print(f"wrote {write('mocap_database', rows, summary)}")


if __name__ == "__main__":
    main()
