"""Builds and runs every fuzz target; writes docs/results/fuzz.json (or, with --smoke, only checks).

    python tests/fuzz/run.py                 # the long run: each target 1 M executions or 90 min
    python tests/fuzz/run.py --smoke         # CI: the regression inputs, then a few seconds each

C++ readers (URDF, SRDF, safetensors) are libFuzzer binaries built with Clang, ASan and UBSan in
build/fuzz; the Python motion capture readers (BVH, ASF, AMC) run under atheris. Seed corpora come
from the real files (data/, ../shared/data, an exported discriminator) and are built in
build/fuzz/corpus; every input that once crashed a target, and the hand-made bad inputs, are kept in
tests/fuzz/regressions/<target>/ and replayed first. The C++ targets mutate with a dictionary of their
format's keywords and boundary numbers (tests/fuzz/dict/). Targets run two at a time (the machine's cores).

A target's search is its corpus (build/fuzz/work/<target>): a run continues the campaign the last
one left there, and counts its executions on top of the last run's, as long as the code under test is
the same — the same fuzz binary (C++) or the same harness and readers (Python), by SHA-256. A target
whose code changed, or whose corpus is gone (a fresh clone), starts a new campaign; --fresh starts
every target anew. --runs is the campaign's total: a target that has it already is only replayed.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from datetime import datetime, timezone
from pathlib import Path

from advplan.runs import write_json

REPO = Path(__file__).resolve().parents[2]
SHARED = Path(os.environ.get("ADVPLAN_SHARED_DATA", REPO.parent / "shared" / "data"))
BUILD = REPO / "build" / "fuzz"
REGRESSIONS = Path(__file__).resolve().parent / "regressions"
#: libFuzzer dictionaries (<target>.dict): the formats' keywords and boundary numbers, so that
#: mutations build headers and tags rather than waiting for them to appear byte by byte.
DICTIONARIES = Path(__file__).resolve().parent / "dict"
#: What libFuzzer names the inputs it reports.
FINDINGS = ("crash-", "leak-", "timeout-", "oom-")
CPP_TARGETS = ("urdf", "srdf", "safetensors")
PY_TARGETS = ("bvh", "asf", "amc")
#: Inputs larger than this are not generated (the seeds are cut to it): parsers' edge cases live in
#: the structure, and big inputs only slow the search.
MAX_LEN = 16384
HUMAN_ARM_SRDF = """<?xml version="1.0"?>
<robot name="human_arm">
  <group name="arm"><chain base_link="torso" tip_link="hand"/></group>
  <group name="upper"><joint name="shoulder_0"/><joint name="shoulder_1"/><joint name="shoulder_2"/></group>
  <disable_collisions link1="torso" link2="shoulder" reason="Adjacent"/>
  <disable_collisions link1="elbow" link2="wrist" reason="Never"/>
</robot>
"""


def build() -> None:
    # The virtual environment's cmake and ninja (pip packages) where the system has none.
    os.environ["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"
    clang = shutil.which("clang++-14") or shutil.which("clang++")
    if clang is None:
        sys.exit("fuzzing needs Clang with its fuzzer runtime: tools/ensure-system-deps.sh fuzz "
                 "(Debian packages clang-14 and libclang-rt-14-dev)")
    subprocess.run(["cmake", "-S", str(REPO), "-B", str(BUILD), "-G", "Ninja", f"-DCMAKE_CXX_COMPILER={clang}",
                    "-DCMAKE_BUILD_TYPE=RelWithDebInfo", "-DADVPLAN_BUILD_FUZZERS=ON", "-DADVPLAN_BUILD_PYTHON=OFF",
                    "-DADVPLAN_BUILD_TESTS=OFF", "-DADVPLAN_NATIVE=OFF"], check=True, stdout=subprocess.DEVNULL)
    jobs = os.environ.get("ADVPLAN_FUZZ_BUILD_JOBS", str(os.cpu_count() or 2))
    subprocess.run(["cmake", "--build", str(BUILD), "--parallel", jobs], check=True)


def seed_corpora() -> dict[str, Path]:
    """build/fuzz/corpus/<target>/: real files, cut to MAX_LEN where they are longer."""
    root = BUILD / "corpus"
    corpora = {}
    seeds: dict[str, list[tuple[str, bytes]]] = {t: [] for t in (*CPP_TARGETS, *PY_TARGETS)}
    for urdf in sorted([*(REPO / "data").rglob("*.urdf"), *(SHARED / "robots").rglob("*.urdf")]):
        seeds["urdf"].append((urdf.name, urdf.read_bytes()))
    seeds["srdf"].append(("human_arm.srdf", HUMAN_ARM_SRDF.encode()))
    for srdf in sorted((SHARED / "robots").rglob("*.srdf")):
        seeds["srdf"].append((srdf.name, srdf.read_bytes()))
    seeds["safetensors"] += exported_weights()
    mocap = SHARED / "cmu-mocap"
    for bvh in sorted((mocap / "bvh").rglob("*.bvh"))[::20]:
        seeds["bvh"].append((bvh.name, shorten_bvh(bvh.read_text())))
    for asf in sorted((mocap / "asf-amc").rglob("*.asf")):
        seeds["asf"].append((asf.name, asf.read_bytes()))
    for amc in sorted((mocap / "asf-amc").rglob("*.amc")):
        seeds["amc"].append((amc.name, amc.read_bytes()[:MAX_LEN]))
    for target, files in seeds.items():
        folder = root / target
        shutil.rmtree(folder, ignore_errors=True)
        folder.mkdir(parents=True)
        for name, data in files:
            (folder / name).write_bytes(data[:MAX_LEN] if target != "safetensors" else data)
        corpora[target] = folder
    return corpora


def shorten_bvh(text: str, frames: int = 3) -> bytes:
    """A real BVH with its motion cut to a few frames (and the frame count to match)."""
    head, _, motion = text.partition("MOTION")
    lines = motion.strip().splitlines()
    kept = lines[2:2 + frames]
    return (f"{head}MOTION\nFrames: {len(kept)}\n{lines[1]}\n" + "\n".join(kept) + "\n").encode()


def exported_weights() -> list[tuple[str, bytes]]:
    """An exported discriminator (default and small architectures), as the loop writes them."""
    from advplan import discriminator as D

    out = []
    with tempfile.TemporaryDirectory() as folder:
        for name, architecture in (("default", D.Architecture()), ("small", D.Architecture(samples=8, channels=(4,),
                                                                                          kernel=3, strides=(1,)))):
            path = D.export_discriminator(D.Discriminator(architecture), Path(folder) / f"{name}.safetensors",
                                          key_links=["shoulder", "elbow", "hand"])
            out.append((path.name, path.read_bytes()))
    return out


def command(target: str, *args: str) -> list[str]:
    if target in CPP_TARGETS:
        return [str(BUILD / f"fuzz_{target}"), *args]
    return [sys.executable, str(Path(__file__).resolve().parent / "fuzz_mocap.py"), target, *args]


def replay_regressions(target: str) -> int:
    """Runs the target on every kept crash input; returns how many still fail."""
    inputs = sorted((REGRESSIONS / target).glob("*")) if (REGRESSIONS / target).is_dir() else []
    if not inputs:
        return 0
    result = subprocess.run(command(target, *map(str, inputs)), capture_output=True, text=True, check=False)
    if result.returncode != 0:
        print(result.stdout[-3000:], result.stderr[-3000:], sep="\n")
    return 0 if result.returncode == 0 else len(inputs)


def code_digest(target: str) -> str:
    """SHA-256 of what a target's executions tested: its fuzz binary (which holds every line of C++ it
    runs), or the atheris harness and the Python readers it drives."""
    if target in CPP_TARGETS:
        files = [BUILD / f"fuzz_{target}"]
    else:
        package = REPO / "python" / "advplan"
        files = [Path(__file__).resolve().parent / "fuzz_mocap.py", package / "mocap.py", package / "human_motion.py"]
    digest = hashlib.sha256()
    for path in files:
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


def work_corpus(target: str, smoke: bool = False) -> Path:
    """Where a target's search keeps the inputs it found (the seeds stay as they are); the smoke run
    has its own, so that make test never touches a campaign's."""
    return BUILD / ("smoke" if smoke else "work") / target


def campaign_so_far(row: dict, digest: str, work: Path) -> dict | None:
    """The campaign a run continues: the last run's row's, if that run tested the same code (`digest`)
    and left its corpus in `work`; else None (a new campaign)."""
    if not row or row.get("digest") != digest or not work.is_dir() or not any(work.iterdir()):
        return None
    return row.get("campaign") or {"executions": row["executions"], "seconds": row["seconds"], "runs": 1,
                                   "since": row["date"]}


def fuzz(target: str, corpus: Path, runs: int, seconds: int, seed: int, smoke: bool) -> dict:
    artifacts = BUILD / "artifacts" / target
    shutil.rmtree(artifacts, ignore_errors=True)  # what an earlier run found is in regressions/ or fixed
    artifacts.mkdir(parents=True)
    work = work_corpus(target, smoke)
    if smoke:
        shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True, exist_ok=True)
    dictionary = DICTIONARIES / f"{target}.dict"
    options = [f"-dict={dictionary}"] if dictionary.is_file() else []
    start = time.perf_counter()
    result = subprocess.run(command(target, str(work), str(corpus), *options, f"-runs={runs}", f"-max_total_time={seconds}",
                                    f"-max_len={MAX_LEN}", f"-seed={seed}", "-timeout=20", "-rss_limit_mb=4096", "-print_final_stats=1",
                                    f"-artifact_prefix={artifacts}/"),
                            capture_output=True, text=True, check=False)
    log = result.stdout + result.stderr
    (BUILD / f"{target}.log").write_text(log)
    executions = [int(m) for m in re.findall(r"stat::number_of_executed_units:\s*(\d+)", log)]
    coverage = [int(m) for m in re.findall(r"cov: (\d+)", log)]
    features = [int(m) for m in re.findall(r"ft: (\d+)", log)]
    crashes = sorted(p.name for p in artifacts.iterdir() if p.name.startswith(FINDINGS))
    return {"target": target, "engine": "libFuzzer" if target in CPP_TARGETS else "atheris",
            "executions": executions[-1] if executions else 0,
            "coverage_edges": max(coverage) if coverage else 0, "features": max(features) if features else 0,
            "seconds": round(time.perf_counter() - start, 1), "exit_code": result.returncode,
            "crash_inputs": crashes, "seed_files": len(list(corpus.iterdir())),
            "dictionary": dictionary.name if options else None}


def table(rows: list[dict]) -> str:
    """docs/reliability.md's fuzzing table: each target's campaign (its runs on one corpus and code)."""
    lines = ["| target | engine | executions | runs | time | coverage (edges) | crashes found | open | dictionary | last run |",
             "|---|---|---:|---:|---:|---:|---:|---:|---|---|"]
    for row in rows:
        campaign = row["campaign"]
        lines.append(f"| {row['target']} | {row['engine']} | {campaign['executions']:,} | {campaign['runs']} | "
                     f"{campaign['seconds']:.0f} s | {row['coverage_edges']:,} | {row['crashes_found']} | "
                     f"{row['crashes_open']} | {'yes' if row.get('dictionary') else '–'} | {row['date'][:10]} |")
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--smoke", action="store_true", help="regression inputs and a few seconds per target (CI)")
    parser.add_argument("--runs", type=int, default=1_000_000, help="executions per target, over its campaign")
    parser.add_argument("--seconds", type=int, default=5400,
                        help="a cap per target and run (srdf runs ≈ 210 executions/s: ≈ 80 min for 1 M)")
    parser.add_argument("--targets", nargs="*", default=[*CPP_TARGETS, *PY_TARGETS])
    parser.add_argument("--seed", type=int, default=1, help="libFuzzer's seed (the same seed, the same search)")
    parser.add_argument("--fresh", action="store_true", help="forget the corpora found so far: new campaigns")
    args = parser.parse_args()
    if unknown := sorted(set(args.targets) - {*CPP_TARGETS, *PY_TARGETS}):
        parser.error(f"unknown targets {unknown}; the targets are {[*CPP_TARGETS, *PY_TARGETS]}")
    if args.smoke:
        args.runs, args.seconds = 2000, 20
    out = REPO / "docs" / "results" / "fuzz.json"
    build()
    corpora = seed_corpora()
    digests = {t: code_digest(t) for t in args.targets}
    previous = json.loads(out.read_text()) if out.is_file() and not args.smoke else {"targets": []}
    earlier = {r["target"]: r for r in previous["targets"]}
    campaigns = {}  # target -> the campaign so far, where this run continues one (the smoke run continues none)
    for target in [] if args.smoke else args.targets:
        work = work_corpus(target)
        if args.fresh:
            shutil.rmtree(work, ignore_errors=True)
        elif (campaign := campaign_so_far(earlier.get(target, {}), digests[target], work)) is not None:
            campaigns[target] = campaign
        elif work.is_dir():
            print(f"{target}: its code changed since the last run (or no run recorded it): a new campaign")
            shutil.rmtree(work)
    open_regressions = {t: replay_regressions(t) for t in args.targets}
    todo = [t for t in args.targets if campaigns.get(t, {}).get("executions", 0) < args.runs]
    for target in sorted(set(args.targets) - set(todo)):
        print(f"{target}: its campaign has {campaigns[target]['executions']:,} executions already; replayed only")

    def run(target: str) -> dict:
        done = campaigns.get(target, {}).get("executions", 0)
        return fuzz(target, corpora[target], args.runs - done, args.seconds, args.seed, args.smoke)

    with ThreadPoolExecutor(max_workers=2) as pool:
        rows = list(pool.map(run, todo))
    date = datetime.now(timezone.utc).isoformat(timespec="seconds")
    for row in rows:
        target = row["target"]
        # regressions/ also keeps hand-made bad inputs (tools/make-bad-weights.py); crashes are libFuzzer's names.
        kept = {p.name for p in (REGRESSIONS / target).glob("*") if p.name.startswith(FINDINGS)}
        row["crashes_found"] = len(kept | set(row["crash_inputs"]))  # ever found: kept ones and new ones
        row["crashes_open"] = open_regressions[target] + len(row["crash_inputs"])
        so_far = campaigns.get(target, {"executions": 0, "seconds": 0.0, "runs": 0, "since": date})
        row["campaign"] = {"executions": so_far["executions"] + row["executions"],
                           "seconds": round(so_far["seconds"] + row["seconds"], 1),
                           "runs": so_far["runs"] + 1, "since": so_far["since"]}
        row["digest"] = digests[target]
        print(f"{target:12s} {row['engine']:9s} {row['executions']:>9,} executions {row['seconds']:>6.0f} s "
              f"(campaign {row['campaign']['executions']:,} in {row['campaign']['runs']} runs)  "
              f"coverage {row['coverage_edges']:>5} edges  crashes found {row['crashes_found']}, open {row['crashes_open']}")
    failed = [r["target"] for r in rows if r["crashes_open"] or r["exit_code"] != 0]
    failed += [t for t in args.targets if t not in todo and open_regressions[t]]
    if not args.smoke:
        # A run of some targets replaces their rows and keeps the others' (each row has its date).
        for row in rows:
            row.update(date=date, settings={"runs": args.runs, "max_seconds": args.seconds, "max_len": MAX_LEN})
        kept = [{"date": previous.get("date"), "settings": previous.get("settings"), **r} for r in previous["targets"]]
        merged = {r["target"]: r for r in kept} | {r["target"]: r for r in rows}
        order = [*CPP_TARGETS, *PY_TARGETS]
        payload = {"machine": {"cpus": os.cpu_count(), "platform": platform.platform()},
                   "command": "make fuzz (python tests/fuzz/run.py)",
                   "targets": sorted(merged.values(), key=lambda r: order.index(r["target"]))}
        write_json(out, payload)
        print(f"wrote {out}; its table for docs/reliability.md (tests/python/test_docs.py compares them):")
        print(table(payload["targets"]))
    if failed:
        print(f"findings in {failed}: inputs in {BUILD / 'artifacts'}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
