"""Run folders: everything a long run writes goes into one folder, atomically, so that an
interrupted run resumes from its last complete iteration."""

from __future__ import annotations

import json
import os
import re
import shutil
import tempfile
import time
import zipfile
from collections.abc import Callable, Collection, Sequence
from pathlib import Path
from typing import Any

import numpy as np

#: What the run-folder readers accept (docs/bad-inputs.md): a run folder may come from someone else
#: (a shared run, a resumed one), so its files are untrusted like any other. A run's own files are
#: far smaller (the committed runs' largest JSON is 0.2 MB, their largest npz a few MB unpacked).
LIMITS = {"json_bytes": 64 << 20, "npz_bytes": 1 << 30}
_ITERATION = re.compile(r"^iteration_(\d{3,})$")


class RunFolderError(ValueError):
    """A file in a run folder that cannot be read as what it should be; the message names the file."""


def read_json(path: Path) -> Any:
    """A JSON file of a run folder, within LIMITS["json_bytes"]; RunFolderError naming the file (and
    the line) when it is not JSON."""
    path = Path(path)
    size = path.stat().st_size
    if size > LIMITS["json_bytes"]:
        raise RunFolderError(f"{path}: {size} bytes, more than the {LIMITS['json_bytes']} bytes a run's JSON file may take")
    try:
        return json.loads(path.read_bytes().decode("utf-8"))
    except UnicodeDecodeError as error:
        raise RunFolderError(f"{path}: not UTF-8 text (byte {error.start})") from None
    except json.JSONDecodeError as error:
        raise RunFolderError(f"{path}:{error.lineno}:{error.colno}: not JSON: {error.msg}") from None


def write_json(path: Path, payload: Any) -> None:
    """Writes JSON atomically (see write_text)."""
    write_text(path, json.dumps(payload, indent=2, default=_jsonable) + "\n")


def write_text(path: Path, text: str) -> None:
    """Writes via a temporary file and a rename: readers see the old file or the new one."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.NamedTemporaryFile("w", dir=path.parent, suffix=".tmp", delete=False) as handle:
        handle.write(text)
    os.replace(handle.name, path)


class RunClock:
    """The wall time spent on one run folder over every invocation that worked in it, so that a run
    resumed after an interruption reports the whole: what earlier invocations recorded in
    wall_time.json, plus this one's so far. record() writes it (atomically); the loop records after
    every iteration, so a killed run loses at most the iteration it was in. (Resuming a finished run
    adds the little that takes.)"""

    FILE = "wall_time.json"

    def __init__(self, run_dir: str | Path) -> None:
        self.path = Path(run_dir) / self.FILE
        self.earlier = 0.0
        if self.path.is_file():
            recorded = read_json(self.path)
            seconds = recorded.get("seconds") if isinstance(recorded, dict) else None
            if not isinstance(seconds, (int, float)) or isinstance(seconds, bool) or not np.isfinite(seconds) or seconds < 0:
                raise RunFolderError(f"{self.path}: expected {{\"seconds\": a number ≥ 0}}, got {recorded!r:.200}")
            self.earlier = float(seconds)
        self.started = time.perf_counter()

    def seconds(self) -> float:
        return self.earlier + time.perf_counter() - self.started

    def record(self) -> float:
        """Writes the time so far to the folder and returns it."""
        seconds = self.seconds()
        write_json(self.path, {"seconds": seconds})
        return seconds


def as_json(payload: Any) -> Any:
    """payload as it reads back from a JSON file (tuples become lists, numpy scalars numbers)."""
    return json.loads(json.dumps(payload, default=_jsonable))


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


class IterationFolder:
    """iteration_NNN/ in a run folder. It is filled under a temporary name and renamed into place
    when complete, so a folder with the final name is always whole."""

    def __init__(self, run: Path, iteration: int) -> None:
        self.final = run / f"iteration_{iteration:03d}"
        self.partial = run / f".iteration_{iteration:03d}.partial"

    def __enter__(self) -> Path:
        shutil.rmtree(self.partial, ignore_errors=True)  # the remains of an interrupted attempt
        self.partial.mkdir(parents=True)
        return self.partial

    def __exit__(self, kind, value, traceback) -> None:
        if kind is None:
            shutil.rmtree(self.final, ignore_errors=True)
            os.replace(self.partial, self.final)


def complete_iterations(run: Path) -> list[int]:
    """Indices of the complete iteration folders, in order."""
    found = []
    for child in run.glob("iteration_*"):
        match = _ITERATION.match(child.name)
        if match and child.is_dir() and (child / "metrics.json").is_file():
            found.append(int(match.group(1)))
    return sorted(found)


def save_paths(path: Path, paths: list[np.ndarray], **arrays: np.ndarray) -> None:
    """Paths of differing lengths in one npz (concatenated states and their lengths), atomically;
    `arrays` are stored beside them under their names."""
    if {"states", "lengths"} & set(arrays):
        raise ValueError("save_paths: 'states' and 'lengths' are the paths' own entries")
    lengths = np.array([len(p) for p in paths], dtype=np.int64)
    states = np.concatenate([np.asarray(p, dtype=float) for p in paths]) if paths else np.zeros((0, 0))
    path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.NamedTemporaryFile(dir=path.parent, suffix=".tmp", delete=False) as handle:
        np.savez_compressed(handle, states=states, lengths=lengths, **arrays)
    os.replace(handle.name, path)


def load_paths(path: Path) -> list[np.ndarray]:
    return load_paths_and_arrays(path)[0]


def load_paths_and_arrays(path: Path) -> tuple[list[np.ndarray], dict[str, np.ndarray]]:
    """What save_paths wrote: the paths, and the arrays stored beside them. Checked before it is
    trusted: at most LIMITS["npz_bytes"] unpacked (judged from the archive's directory, before
    anything is inflated), no pickles, path lengths ≥ 0 that add up to the states, finite states;
    RunFolderError naming the file otherwise."""
    path = Path(path)
    try:
        with zipfile.ZipFile(path) as archive:
            unpacked = sum(member.file_size for member in archive.infolist())
        if unpacked > LIMITS["npz_bytes"]:
            raise RunFolderError(f"{path}: {unpacked} bytes unpacked, more than the {LIMITS['npz_bytes']} bytes "
                                 "a run's npz file may take")
        with np.load(path, allow_pickle=False) as data:
            missing = {"states", "lengths"} - set(data.files)
            if missing:
                raise RunFolderError(f"{path}: no {sorted(missing)} (not written by save_paths)")
            states, lengths = data["states"], data["lengths"]
            arrays = {name: data[name] for name in data.files if name not in ("states", "lengths")}
    except (zipfile.BadZipFile, OSError, ValueError, EOFError) as error:
        if isinstance(error, RunFolderError | FileNotFoundError):
            raise
        raise RunFolderError(f"{path}: not a readable npz file ({error})") from None
    if lengths.ndim != 1 or lengths.dtype.kind not in "iu" or (lengths < 0).any() or (lengths > len(states)).any():
        raise RunFolderError(f"{path}: 'lengths' must be whole numbers 0 … {len(states)}, got {lengths.dtype} "
                             f"of shape {lengths.shape}")
    if int(lengths.sum()) != len(states):  # each ≤ len(states): the int64 sum cannot wrap
        raise RunFolderError(f"{path}: the path lengths add up to {int(lengths.sum())}, the file holds {len(states)} states")
    if states.dtype.kind != "f" or not np.isfinite(states).all():
        raise RunFolderError(f"{path}: 'states' must be finite floating-point numbers, got {states.dtype}"
                             + (" with NaN or infinity" if states.dtype.kind == "f" else ""))
    offsets = np.concatenate([[0], np.cumsum(lengths)])
    return [states[offsets[i]:offsets[i + 1]] for i in range(len(lengths))], arrays


def finished_run(run_dir: Path, iterations: int, experiment: dict[str, Any]) -> bool:
    """The run in run_dir holds iterations 0 … `iterations`, made with these very experiment settings
    (as its settings.json records them): a study may reuse it instead of running it again."""
    recorded = run_dir / "settings.json"
    return (len(complete_iterations(run_dir)) == iterations + 1 and recorded.is_file()
            and read_json(recorded).get("experiment") == as_json(experiment))


def ablation_study(out: Path, variants: Sequence[str], seeds: Sequence[int], only: Collection[str] | None,
                   run: Callable[[int, str], dict[str, Any]], table: Callable[[dict[str, Any]], str],
                   **fields: Any) -> dict[str, Any]:
    """An ablation: one row per variant in `variants`' order — those in `only` (every one when None)
    from run(position, name), each other one as out/results.json holds it from an earlier ablation
    with the same seeds (left out where it holds none), so variants run apart, or added later, are
    shown together. Writes out/results.json (seeds, `fields`, the rows' summed wall time, the rows)
    and out/results.md (table(summary)); returns the summary."""
    unknown = set(only or ()) - set(variants)
    if unknown:
        raise ValueError(f"unknown ablation variants {sorted(unknown)} (known: {list(variants)})")
    earlier: dict[str, dict[str, Any]] = {}
    path = out / "results.json"
    if only is not None and path.is_file():
        previous = read_json(path)
        if not isinstance(previous, dict) or not isinstance(previous.get("variants"), list):
            raise RunFolderError(f"{path}: not an ablation's results (no list of variants)")
        if previous.get("seeds") == list(seeds):
            for i, row in enumerate(previous["variants"]):
                # A row: a variant's name and its iterations (a study's), or its scenes' (the suite's).
                if not (isinstance(row, dict) and isinstance(row.get("variant"), str)
                        and (isinstance(row.get("iterations"), list) or isinstance(row.get("scenes"), dict))):
                    raise RunFolderError(f"{path}: variants[{i}] is not an ablation row (a variant's name and its "
                                         "iterations, or its scenes')")
                earlier[row["variant"]] = row
    rows = [run(index, name) if only is None or name in only else earlier[name]
            for index, name in enumerate(variants) if only is None or name in only or name in earlier]
    summary = {"seeds": list(seeds), **fields, "wall_time_s": float(sum(r.get("wall_time_s", 0.0) for r in rows)),
               "variants": rows}
    write_json(path, summary)
    write_text(out / "results.md", table(summary))
    return summary


#: Unit suffixes of figure names: a figure's sd keeps its unit last (rmse_elbow_m → rmse_elbow_sd_m).
_UNITS = ("_m", "_deg", "_s")


def sd_name(figure: str) -> str:
    """The name of a figure's standard deviation: <figure>_sd, before its unit suffix if it has one."""
    for unit in _UNITS:
        if figure.endswith(unit):
            return f"{figure[: -len(unit)]}_sd{unit}"
    return f"{figure}_sd"


def mean_and_sd(records: list[dict[str, Any]], figures: tuple[str, ...], groups: tuple[str, ...] = ()) -> dict[str, Any]:
    """Of each figure the records hold: the mean, the sd (ddof 1; 0 for one record; sd_name) and the
    values themselves (<figure>_runs); and the same of each group's figures (records may hold a
    dict of figures under a group's name, e.g. the test motions of unseen subjects)."""
    row: dict[str, Any] = {}
    for figure in figures:
        values = [r[figure] for r in records if figure in r]
        if values:
            row[figure] = float(np.mean(values))
            row[sd_name(figure)] = float(np.std(values, ddof=1)) if len(values) > 1 else 0.0
            row[f"{figure}_runs"] = [float(v) for v in values]
    for group in groups:
        present = [r[group] for r in records if r.get(group)]
        if present:
            row[group] = mean_and_sd(present, figures)
    return row


def pooled(records: list[dict[str, Any]], successes: str, queries: str) -> dict[str, Any]:
    """A rate over several runs (seeds) whose denominators may differ: successes over queries summed
    (`rate`, what targets are judged on), the sums, and each run's own rate (`per_seed`)."""
    hits, total = sum(r[successes] for r in records), sum(r[queries] for r in records)
    return {"rate": hits / total if total else float("nan"), "successes": hits, "queries": total,
            "per_seed": [r[successes] / r[queries] if r[queries] else float("nan") for r in records]}


def aggregate(runs: list[list[dict[str, Any]]], figures: tuple[str, ...], groups: tuple[str, ...] = ()) -> list[dict[str, Any]]:
    """Per iteration of several runs (seeds) with the same iterations: mean_and_sd of the figures."""
    return [{"iteration": records[0]["iteration"], **mean_and_sd(list(records), figures, groups)}
            for records in zip(*runs, strict=True)]
