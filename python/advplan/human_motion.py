"""Arm motions from a motion capture database: extraction, velocity splits and a cache.

Every trial (ASF/AMC or BVH, see advplan.mocap) gives both arms as shoulder, elbow and wrist
positions in metres, in the body frame of the thorax with the shoulder as origin: x forward, y left,
z up, the frame of advplan's human arm (a T-pose is the arm's zero configuration). The left arm is
mirrored (y → −y) onto a right arm. Each arm is then cut into motions where the wrist, relative to
the shoulder, moves at least `speed_threshold` (τ_v), and each motion is sampled at `state_rate_hz`.

Trials are parsed in parallel (one process per core), each worker returning only its motions, so
memory stays bounded by the motions, never by the frames of the whole database; a file that cannot
be read is reported and skipped, not fatal. The result is cached as one npz named by a hash of the
files (paths, sizes, modification times) and the settings, so it is rebuilt when either changes.
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import json
import multiprocessing
import os
import re
import warnings
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from itertools import pairwise
from pathlib import Path

import numpy as np

from advplan import mocap
from advplan.runs import load_paths_and_arrays, save_paths

#: Bump when the extraction changes, so that old caches are not used.
CACHE_VERSION = 3
KEY_POINTS = ("shoulder", "elbow", "wrist")
#: CMU thorax frame (X left, Y up, Z forward) → body frame (x forward, y left, z up).
_CMU_TO_BODY = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
_MIRROR = np.diag([1.0, -1.0, 1.0])
_TRIAL = re.compile(r"^(\d+)_(\d+)$")


@dataclass(frozen=True)
class MotionSettings:
    #: τ_v: a motion is a stretch where the wrist moves at least this fast relative to the shoulder (m/s).
    speed_threshold: float = 0.5
    #: The speed at a frame is the displacement over this window (centred), divided by it.
    speed_window_s: float = 0.1
    min_duration_s: float = 0.3
    #: Longer stretches are cut into equal pieces no longer than this.
    max_duration_s: float = 1.5
    #: Motions whose wrist ends closer than this to where it started are dropped (nothing to plan).
    min_travel_m: float = 0.1
    state_rate_hz: float = 30.0
    #: Frame rate where neither the file nor the database's trial index says (ASF/AMC files store none).
    default_frame_rate_hz: float = 120.0


@dataclass
class ArmMotions:
    """Motions of right (and mirrored left) arms: key points (n_i, 3, 3) = shoulder, elbow, wrist, in
    metres, body frame, shoulder at the origin; with where each came from."""

    points: list[np.ndarray]
    trials: list[str]          #: "SS_TT"
    sides: list[str]           #: "right" or "left" (mirrored)
    start_frames: list[int]    #: first frame of the motion in its trial (the T-pose of a BVH not counted)
    frame_rates: list[float]   #: of the trial, Hz
    sources: list[str]         #: file read, relative to the database
    settings: MotionSettings
    #: Files that could not be read, each "path: why" (skipped; the other trials are loaded).
    skipped: list[str] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.points)

    def subject(self, i: int) -> str:
        return self.trials[i].split("_")[0]

    def states(self) -> int:
        return int(sum(len(p) for p in self.points))

    def select(self, indices) -> ArmMotions:
        pick = [int(i) for i in indices]
        return ArmMotions([self.points[i] for i in pick], [self.trials[i] for i in pick], [self.sides[i] for i in pick],
                          [self.start_frames[i] for i in pick], [self.frame_rates[i] for i in pick],
                          [self.sources[i] for i in pick], self.settings, list(self.skipped))

    def save(self, path: Path) -> None:
        save_paths(path, self.points, trials=np.array(self.trials, dtype=str), sides=np.array(self.sides, dtype=str),
                   start_frames=np.array(self.start_frames, dtype=np.int64),
                   frame_rates=np.array(self.frame_rates, dtype=float), sources=np.array(self.sources, dtype=str),
                   settings=np.array(json.dumps(dataclasses.asdict(self.settings))),
                   skipped=np.array(self.skipped, dtype=str))

    @classmethod
    def load(cls, path: Path) -> ArmMotions:
        points, data = load_paths_and_arrays(path)
        return cls(points, [str(t) for t in data["trials"]], [str(s) for s in data["sides"]],
                   [int(f) for f in data["start_frames"]], [float(r) for r in data["frame_rates"]],
                   [str(s) for s in data["sources"]], MotionSettings(**json.loads(str(data["settings"]))),
                   [str(s) for s in data["skipped"]] if "skipped" in data else [])


# ---------------------------------------------------------------- one trial → arms
def _body_frame(thorax: np.ndarray, shoulder: np.ndarray, points: np.ndarray, mirror: bool) -> np.ndarray:
    """points (N, k, 3) world → body frame of the thorax rotation (N, 3, 3), origin at the shoulder."""
    local = np.einsum("nji,nkj->nki", thorax, points - shoulder[:, None, :])  # Rᵀ (p − shoulder)
    body = local @ _CMU_TO_BODY.T
    return body @ _MIRROR if mirror else body


def bvh_arms(motion: mocap.BvhMotion) -> dict[str, np.ndarray]:
    """Both arms of a cgspeed BVH: {"right": (N, 3, 3), "left": (N, 3, 3)} (left mirrored). The
    conversion lost the rwrist bone, so the anatomical wrist is RightForeArm + 1.5 (RightHand − RightForeArm)
    (rradius = 2 × rwrist in CMU skeletons)."""
    arms = {}
    names = ["Spine1"] + [f"{prefix}{bone}" for prefix in ("Right", "Left") for bone in ("Arm", "ForeArm", "Hand")]
    positions, rotations = motion.transforms(names)  # both arms in one pass over the skeleton
    for k, side in enumerate(("right", "left")):
        shoulder, elbow, radius_end = positions[:, 1 + 3 * k], positions[:, 2 + 3 * k], positions[:, 3 + 3 * k]
        wrist = elbow + 1.5 * (radius_end - elbow)
        arms[side] = _body_frame(rotations[:, 0], shoulder, np.stack([shoulder, elbow, wrist], axis=1), side == "left")
    return arms


def amc_arms(skeleton: mocap.AsfSkeleton, motion: mocap.AmcMotion) -> dict[str, np.ndarray]:
    """Both arms of an ASF/AMC trial (left mirrored): shoulder = start of humerus, elbow = start of
    radius, wrist = end of the wrist bone."""
    arms = {}
    for side, s in (("right", "r"), ("left", "l")):
        positions, rotations = mocap.amc_transforms(skeleton, motion, ["thorax", f"{s}humerus", f"{s}radius", f"{s}wrist:end"])
        arms[side] = _body_frame(rotations[:, 0], positions[:, 1], positions[:, 1:], side == "left")
    return arms


# ---------------------------------------------------------------- velocity splits
def split_by_speed(points: np.ndarray, frame_rate: float, settings: MotionSettings) -> list[tuple[int, int]]:
    """[first, last] frame pairs of the motions in one arm's key points (N, 3, 3): stretches whose
    wrist speed (relative to the shoulder) stays ≥ τ_v, at least min_duration_s long, cut into equal
    pieces of at most max_duration_s, and moving the wrist at least min_travel_m overall."""
    wrist = points[:, 2]
    n = len(wrist)
    half = max(1, round(settings.speed_window_s * frame_rate / 2))
    if n < 2 * half + 1:
        return []
    speed = np.zeros(n)
    speed[half:n - half] = np.linalg.norm(wrist[2 * half:] - wrist[:n - 2 * half], axis=1) * frame_rate / (2 * half)
    fast = np.concatenate([[False], speed >= settings.speed_threshold, [False]])
    edges = np.flatnonzero(np.diff(fast.astype(np.int8)))
    motions = []
    for first, end in zip(edges[::2], edges[1::2]):  # frames first … end − 1 are fast
        frames = end - first
        if frames < settings.min_duration_s * frame_rate:
            continue
        pieces = int(np.ceil(frames / (settings.max_duration_s * frame_rate)))
        cuts = np.linspace(first, end - 1, pieces + 1).round().astype(int)
        for a, b in pairwise(cuts):
            if np.linalg.norm(wrist[b] - wrist[a]) >= settings.min_travel_m:
                motions.append((int(a), int(b)))
    return motions


def sample_states(points: np.ndarray, first: int, last: int, frame_rate: float, rate: float) -> np.ndarray:
    """Frames first … last (inclusive) at `rate` Hz, the last frame always included."""
    step = max(1, round(frame_rate / rate))
    index = list(range(first, last + 1, step))
    if index[-1] != last:
        index.append(last)
    return points[index]


# ---------------------------------------------------------------- a database
def _trial_frame_rates(database: Path) -> dict[str, float]:
    """Frame rates from a CMU trial index CSV (columns Subject, Trial #, …, framerate) if the database
    holds one: cgspeed BVH files say 120 fps for every trial, but some were captured at 60."""
    rates: dict[str, float] = {}
    for index in sorted(database.rglob("cmu_trial_index.csv")):
        with index.open(newline="", encoding="utf-8", errors="replace") as handle:
            for row in csv.DictReader(handle):
                try:
                    rates[f"{int(row['Subject']):02d}_{int(row['Trial #']):02d}"] = float(row["framerate"])
                except (KeyError, TypeError, ValueError):
                    continue
    return rates


def trial_files(database: Path) -> dict[str, Path]:
    """Trial "SS_TT" → its file: the AMC (the original capture, with the real wrist bone) where a
    trial exists in both forms, else the BVH."""
    found: dict[str, Path] = {}
    for path in sorted(database.rglob("*.bvh")):
        if _TRIAL.match(path.stem):
            found[_normal_trial(path.stem)] = path
    for path in sorted(database.rglob("*.amc")):
        if _TRIAL.match(path.stem):
            found[_normal_trial(path.stem)] = path
    return dict(sorted(found.items()))


def _normal_trial(stem: str) -> str:
    subject, trial = _TRIAL.match(stem).groups()
    return f"{int(subject):02d}_{int(trial):02d}"


def _asf_for(amc: Path) -> Path:
    """CMU layout: subjects/SS/SS.asf beside SS_TT.amc."""
    subject = amc.stem.split("_")[0]
    asf = amc.parent / f"{subject}.asf"
    if not asf.is_file():
        raise FileNotFoundError(f"{amc}: no skeleton {asf.name} beside it")
    return asf


def _cache_key(database: Path, files: dict[str, Path], settings: MotionSettings) -> str:
    digest = hashlib.sha256(json.dumps({"version": CACHE_VERSION, "settings": dataclasses.asdict(settings)}).encode())
    for trial, path in files.items():
        stat = path.stat()
        digest.update(f"{trial}:{path.relative_to(database)}:{stat.st_size}:{stat.st_mtime_ns}\n".encode())
        if path.suffix == ".amc":
            asf = _asf_for(path).stat()
            digest.update(f"asf:{asf.st_size}:{asf.st_mtime_ns}\n".encode())
    return digest.hexdigest()[:20]


def default_cache_dir() -> Path:
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "advplan"


def load_arm_motions(database: str | Path, settings: MotionSettings | None = None, *, cache_dir: str | Path | None = None,
                     subjects: tuple[str, ...] | None = None, progress: bool = True, workers: int | None = None) -> ArmMotions:
    """Every arm motion of a CMU database folder (any layout holding SS_TT.bvh files, or SS_TT.amc
    beside SS.asf), or of the given subjects ("01", …) only, parsed on `workers` processes (default:
    one per core this process may use; the result does not depend on it). A file that cannot be read
    is skipped with a warning and listed in ArmMotions.skipped; MocapDatabaseError if none can be.
    Cached in cache_dir (default ~/.cache/advplan; "" disables the cache)."""
    database = Path(database)
    settings = settings or MotionSettings()
    if not database.is_dir():
        raise FileNotFoundError(f"no motion capture database at {database}")
    files = trial_files(database)
    if subjects is not None:
        wanted = {f"{int(subject):02d}" for subject in subjects}
        files = {trial: path for trial, path in files.items() if trial.split("_")[0] in wanted}
    if not files:
        raise FileNotFoundError(f"{database}: no SS_TT.bvh or SS_TT.amc files found"
                                + (f" for subjects {list(subjects)}" if subjects is not None else ""))
    cache = None
    if cache_dir != "":
        cache = Path(cache_dir or default_cache_dir()) / f"arm_motions_{_cache_key(database, files, settings)}.npz"
        if cache.is_file():
            return _warn_if_skipped(database, ArmMotions.load(cache), len(files))
    rates = _trial_frame_rates(database)
    from tqdm.auto import tqdm

    out = ArmMotions([], [], [], [], [], [], settings)
    trials = list(files)
    tasks = [(files[trial], rates.get(trial), settings) for trial in trials]
    if workers is not None and workers < 1:
        raise ValueError(f"load_arm_motions: workers must be ≥ 1 (or None: one per core), got {workers}")
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    workers = min(workers or cores, len(tasks))
    with tqdm(total=len(tasks), desc="motion capture", unit="trial", disable=not progress, leave=False) as bar:
        # In the files' order whatever the worker count, so the motions (and the cache) are the same.
        if workers == 1:
            results = map(_trial_motions, tasks)
        else:
            # fork, as PyTorch's DataLoader does on Linux: a script without a __main__ guard still works
            # (spawn and forkserver import it again in every worker); the workers only parse files.
            method = "fork" if "fork" in multiprocessing.get_all_start_methods() else None
            pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context(method))
            results = pool.map(_trial_motions, tasks, chunksize=max(1, min(16, len(tasks) // (8 * workers))))
        try:
            for trial, (motions, error) in zip(trials, results):
                bar.update()
                if error is not None:
                    out.skipped.append(error)
                    continue
                source = str(files[trial].relative_to(database))
                for side, first, rate, points in motions:
                    out.points.append(points)
                    out.trials.append(trial)
                    out.sides.append(side)
                    out.start_frames.append(first)
                    out.frame_rates.append(rate)
                    out.sources.append(source)
        finally:
            if workers > 1:
                pool.shutdown(cancel_futures=True)
    if len(out.skipped) == len(tasks):
        raise MocapDatabaseError(f"{database}: none of its {len(tasks)} trial files could be read; the first: {out.skipped[0]}")
    if cache is not None:
        out.save(cache)
    return _warn_if_skipped(database, out, len(tasks))


def _warn_if_skipped(database: Path, motions: ArmMotions, trials: int) -> ArmMotions:
    if motions.skipped:
        warnings.warn(f"{database}: {len(motions.skipped)} of {trials} trial files could not be read and were skipped "
                      f"(ArmMotions.skipped lists them); the first: {motions.skipped[0]}", stacklevel=3)
    return motions


class MocapDatabaseError(ValueError):
    """No trial of a motion capture database could be read."""


#: A worker's skeletons, by ASF file (path, size, modification time): a subject's trials share one.
_SKELETONS: dict[tuple[Path, int, int], mocap.AsfSkeleton] = {}


def _trial_motions(task: tuple[Path, float | None, MotionSettings]) -> tuple[list[tuple[str, int, float, np.ndarray]], str | None]:
    """One trial file → its motions (side, first frame, frame rate, states), or the reason it cannot
    be read ("path: why"). Runs in a worker process: returns the motions only, never the frames."""
    path, index_rate, settings = task
    try:
        if path.suffix == ".amc":
            asf = _asf_for(path)
            stat = asf.stat()
            key = (asf, stat.st_size, stat.st_mtime_ns)
            if key not in _SKELETONS:
                _SKELETONS[key] = mocap.read_asf(asf)
            arms = amc_arms(_SKELETONS[key], mocap.read_amc(path, _SKELETONS[key]))
            rate = index_rate or settings.default_frame_rate_hz
        else:
            bvh = mocap.read_bvh(path)
            arms = bvh_arms(bvh)
            rate = index_rate or (1.0 / bvh.frame_time if bvh.frame_time > 0 else settings.default_frame_rate_hz)
    except Exception as error:  # noqa: BLE001 — whatever a bad file raises, the other trials go on (and all failing is an error)
        message = str(error)
        return [], message if message.startswith(str(path)) else f"{path}: {type(error).__name__}: {message}"
    motions = []
    for side, points in arms.items():
        for first, last in split_by_speed(points, rate, settings):
            motions.append((side, first, rate, sample_states(points, first, last, rate, settings.state_rate_hz)))
    return motions, None
