"""Run folders: everything a long run writes goes into one folder, atomically, so that an
interrupted run resumes from its last complete iteration."""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np


def write_json(path: Path, payload: Any) -> None:
    """Writes JSON atomically (see write_text)."""
    write_text(path, json.dumps(payload, indent=2, default=_jsonable) + "\n")


def write_text(path: Path, text: str) -> None:
    """Writes via a temporary file and a rename: readers see the old file or the new one."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.NamedTemporaryFile("w", dir=path.parent, suffix=".tmp", delete=False) as handle:
        handle.write(text)
    os.replace(handle.name, path)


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
        if child.is_dir() and (child / "metrics.json").is_file():
            found.append(int(child.name.split("_")[1]))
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
    """What save_paths wrote: the paths, and the arrays stored beside them."""
    with np.load(path, allow_pickle=False) as data:
        states, lengths = data["states"], data["lengths"]
        arrays = {name: data[name] for name in data.files if name not in ("states", "lengths")}
    offsets = np.concatenate([[0], np.cumsum(lengths)])
    return [states[offsets[i]:offsets[i + 1]] for i in range(len(lengths))], arrays


def finished_run(run_dir: Path, iterations: int, experiment: dict[str, Any]) -> bool:
    """The run in run_dir holds iterations 0 … `iterations`, made with these very experiment settings
    (as its settings.json records them): a study may reuse it instead of running it again."""
    recorded = run_dir / "settings.json"
    return (len(complete_iterations(run_dir)) == iterations + 1 and recorded.is_file()
            and json.loads(recorded.read_text()).get("experiment") == as_json(experiment))


#: Unit suffixes of figure names: a figure's sd keeps its unit last (rmse_elbow_m → rmse_elbow_sd_m).
_UNITS = ("_m", "_deg", "_s")


def sd_name(figure: str) -> str:
    """The name of a figure's standard deviation: <figure>_sd, before its unit suffix if it has one."""
    for unit in _UNITS:
        if figure.endswith(unit):
            return f"{figure[: -len(unit)]}_sd{unit}"
    return f"{figure}_sd"


def mean_and_sd(records: list[dict[str, Any]], figures: tuple[str, ...]) -> dict[str, Any]:
    """Of each figure the records hold: the mean, the sd (ddof 1; 0 for one record; sd_name) and the
    values themselves (<figure>_runs)."""
    row: dict[str, Any] = {}
    for figure in figures:
        values = [r[figure] for r in records if figure in r]
        if values:
            row[figure] = float(np.mean(values))
            row[sd_name(figure)] = float(np.std(values, ddof=1)) if len(values) > 1 else 0.0
            row[f"{figure}_runs"] = [float(v) for v in values]
    return row


def aggregate(runs: list[list[dict[str, Any]]], figures: tuple[str, ...]) -> list[dict[str, Any]]:
    """Per iteration of several runs (seeds) with the same iterations: mean_and_sd of the figures."""
    return [{"iteration": records[0]["iteration"], **mean_and_sd(list(records), figures)}
            for records in zip(*runs, strict=True)]
