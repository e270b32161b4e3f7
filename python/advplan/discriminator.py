"""The discriminator D: a small CNN over the motion representation r, trained with PyTorch on the CPU
and exchanged with the C++ planner as safetensors (never pickles).

D(m) is the probability that m (samples × width, from advplan.MotionEncoder) is a demonstration.
The network, as in Virga et al. (2018): three convolutional layers and one fully connected layer,
binary cross-entropy on logits, Adam with learning rate 1e-3, 10 epochs.
"""

from __future__ import annotations

import json
import os
import tempfile
import time
from collections.abc import Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

# One seed must train one network on any x86-64 CPU, but the kernels PyTorch runs are picked by
# the CPU and round differently: MKL takes other code paths on Intel and AMD processors, and
# ATen's vectorised kernels differ between their generic and AVX2/AVX-512 builds (measured:
# each changes the trained weights). Pinned before torch loads, unless the user set them:
# MKL's conditional numerical reproducibility, and ATen's AVX2 kernels (which give the same bits
# as its AVX-512 ones). oneDNN, whose kernels also depend on the vector width, is switched off
# while training (see _reproducible_kernels).
os.environ.setdefault("MKL_CBWR", "COMPATIBLE")
os.environ.setdefault("ATEN_CPU_CAPABILITY", "avx2")

try:
    import torch  # (after the kernel pins above)
    from safetensors import safe_open
    from safetensors.torch import save_file
    from torch import nn
except ImportError as missing:  # planning with a trained network needs none of this (advplan.DiscriminatorNetwork)
    raise ImportError(f"training the discriminator needs PyTorch and safetensors ({missing.name} is missing): "
                      "pip install 'advplan[train]'") from missing

FORMAT = "advplan.discriminator"
PHIS = ("neg_log", "one_minus")


@dataclass(frozen=True)
class Architecture:
    """Layer sizes. Conv1d over the `samples` resampled states, the representation's `width` values
    as input channels (the same as a 2-D convolution on the 1 × samples × width input whose kernel
    spans the full width), kernel `kernel`, padding kernel // 2, ReLU after each."""

    samples: int = 30
    width: int = 6
    channels: tuple[int, ...] = (16, 16, 16)
    kernel: int = 5
    strides: tuple[int, ...] = (1, 2, 2)

    def lengths(self) -> list[int]:
        lengths, length = [], self.samples
        for stride in self.strides:
            length = (length + 2 * (self.kernel // 2) - self.kernel) // stride + 1
            lengths.append(length)
        return lengths

    def multiply_adds(self) -> int:
        """Multiply-adds of one evaluation (the FLOPs are twice this)."""
        total, in_channels = 0, self.width
        for out_channels, length in zip(self.channels, self.lengths()):
            total += length * out_channels * in_channels * self.kernel
            in_channels = out_channels
        return total + self.channels[-1] * self.lengths()[-1]


class Discriminator(nn.Module):
    """Logits of D for encodings (B, samples, width)."""

    def __init__(self, architecture: Architecture = Architecture()) -> None:
        super().__init__()
        if len(architecture.channels) != len(architecture.strides) or architecture.kernel % 2 == 0:
            raise ValueError(f"architecture: one stride per layer and an odd kernel, got {architecture}")
        self.architecture = architecture
        in_channels = architecture.width
        for i, (out_channels, stride) in enumerate(zip(architecture.channels, architecture.strides), start=1):
            setattr(self, f"conv{i}", nn.Conv1d(in_channels, out_channels, architecture.kernel, stride=stride,
                                                padding=architecture.kernel // 2))
            in_channels = out_channels
        self.fc = nn.Linear(in_channels * architecture.lengths()[-1], 1)

    def forward(self, m: torch.Tensor) -> torch.Tensor:
        a = self.architecture
        if m.ndim != 3 or m.shape[1:] != (a.samples, a.width):
            raise ValueError(f"Discriminator input: expected shape (B, {a.samples}, {a.width}), got {tuple(m.shape)}")
        x = m.transpose(1, 2)
        for i in range(1, len(a.channels) + 1):
            x = torch.relu(getattr(self, f"conv{i}")(x))
        return self.fc(x.flatten(1)).squeeze(1)

    def probability(self, m: np.ndarray) -> np.ndarray:
        """D(m) for encodings (B, samples, width) as numpy."""
        with torch.no_grad():
            return torch.sigmoid(self(torch.as_tensor(np.asarray(m), dtype=torch.float32))).numpy()


@dataclass
class TrainingSettings:
    epochs: int = 10
    learning_rate: float = 1e-3
    batch_size: int = 256
    validation_fraction: float = 0.2
    seed: int = 0
    architecture: Architecture = field(default_factory=Architecture)
    progress: bool = True
    #: Passes over the data are added until at least this many gradient steps are made (a few
    #: hundred prefixes at batch 256 would otherwise get a handful of updates).
    min_steps: int = 0
    weight_decay: float = 0.0
    label_smoothing: float = 0.0
    #: PyTorch's intra-op threads while training: fixed, since a thread count splits reductions
    #: differently (one seed, one network on any machine).
    threads: int = 1


def roc_auc(scores: np.ndarray, labels: np.ndarray) -> float:
    """Area under the ROC curve: the probability that a random positive outscores a random negative
    (ties count half), from ranks."""
    scores, labels = np.asarray(scores, dtype=float), np.asarray(labels).astype(bool)
    n_pos, n_neg = labels.sum(), (~labels).sum()
    if n_pos == 0 or n_neg == 0:
        return float("nan")
    order = np.argsort(scores, kind="mergesort")
    ranks = np.empty(len(scores))
    sorted_scores = scores[order]
    i = 0
    while i < len(scores):  # average ranks over ties
        j = i
        while j + 1 < len(scores) and sorted_scores[j + 1] == sorted_scores[i]:
            j += 1
        ranks[order[i:j + 1]] = (i + j) / 2 + 1
        i = j + 1
    return float((ranks[labels].sum() - n_pos * (n_pos + 1) / 2) / (n_pos * n_neg))


def _check_encodings(name: str, x: np.ndarray, architecture: Architecture) -> np.ndarray:
    x = np.asarray(x, dtype=np.float32)
    expected = (architecture.samples, architecture.width)
    if x.ndim != 3 or x.shape[1:] != expected:
        raise ValueError(f"{name}: expected shape (N, {expected[0]}, {expected[1]}), got {x.shape}")
    if len(x) == 0:
        raise ValueError(f"{name}: no samples")
    if not np.isfinite(x).all():
        raise ValueError(f"{name}: contains NaN or infinity")
    return x


def kernel_report() -> dict[str, str | int]:
    """What decides the bits of a trained network on this machine (recorded in run folders)."""
    return {"torch": torch.__version__, "cpu_capability": torch.backends.cpu.get_cpu_capability(),
            "mkl_cbwr": os.environ.get("MKL_CBWR", ""), "aten_cpu_capability": os.environ.get("ATEN_CPU_CAPABILITY", "")}


@contextmanager
def _reproducible_kernels(threads: int):
    """Fixed thread count, deterministic algorithms and no oneDNN for the block; restores the
    caller's settings afterwards."""
    if threads < 1:
        raise ValueError(f"TrainingSettings.threads must be ≥ 1, got {threads}")
    saved = (torch.get_num_threads(), torch.are_deterministic_algorithms_enabled(), torch.backends.mkldnn.enabled)
    torch.set_num_threads(threads)
    torch.use_deterministic_algorithms(True)
    torch.backends.mkldnn.enabled = False
    try:
        yield
    finally:
        torch.set_num_threads(saved[0])
        torch.use_deterministic_algorithms(saved[1])
        torch.backends.mkldnn.enabled = saved[2]


def train_discriminator(real: np.ndarray, fake: np.ndarray, settings: TrainingSettings | None = None, *,
                        real_groups: np.ndarray | None = None, fake_groups: np.ndarray | None = None,
                        fake_weights: np.ndarray | None = None) -> tuple[Discriminator, list[dict]]:
    """Trains D on demonstrations (`real`, label 1) against planner motions (`fake`, label 0), both
    encodings (N, samples, width) with their prefixes. The classes are weighted to count equally;
    `fake_weights` (N_fake,) weigh the fakes among themselves (e.g. to keep old planner motions in
    play). A seeded random `validation_fraction` of the *motions* is held out: `real_groups` and
    `fake_groups` name each sample's motion (prefix_encodings(..., groups=True) gives them), so all prefixes of a motion
    lie on one side; without them every sample is its own motion. Returns the model and one dict
    per epoch (train_loss, val_loss, val_accuracy, val_auc, seconds)."""
    settings = settings or TrainingSettings()
    a = settings.architecture
    real, fake = _check_encodings("real", real, a), _check_encodings("fake", fake, a)
    groups = []
    for name, samples, given in (("real_groups", real, real_groups), ("fake_groups", fake, fake_groups)):
        given = np.arange(len(samples)) if given is None else np.asarray(given)
        if given.shape != (len(samples),) or not np.issubdtype(given.dtype, np.integer):
            raise ValueError(f"{name}: expected integers of shape ({len(samples)},), got {given.dtype} {given.shape}")
        groups.append(given)
    weights = np.ones(len(fake)) if fake_weights is None else np.asarray(fake_weights, dtype=float)
    if weights.shape != (len(fake),) or not np.isfinite(weights).all() or (weights < 0).any() or weights.sum() <= 0:
        raise ValueError(f"fake_weights: expected {len(fake)} finite weights ≥ 0 with a positive sum, got shape {weights.shape}")
    with _reproducible_kernels(settings.threads):
        return _train(real, fake, groups[0], groups[1], weights, settings)


def _train(real: np.ndarray, fake: np.ndarray, real_groups: np.ndarray, fake_groups: np.ndarray,
           fake_weights: np.ndarray, settings: TrainingSettings) -> tuple[Discriminator, list[dict]]:
    a = settings.architecture
    torch.manual_seed(settings.seed)
    rng = np.random.default_rng(settings.seed)
    x = torch.from_numpy(np.concatenate([real, fake]))
    y = torch.cat([torch.ones(len(real)), torch.zeros(len(fake))])
    # Each class carries half the total weight, whatever their sizes; fakes among themselves as asked.
    fake_share = fake_weights / fake_weights.sum()
    w = torch.from_numpy(np.concatenate([np.full(len(real), len(x) / (2 * len(real))), fake_share * len(x) / 2]).astype(np.float32))
    # Validation by motion: a motion's prefixes are near-copies of each other.
    real_ids, fake_ids = np.unique(real_groups, return_inverse=True)[1], np.unique(fake_groups, return_inverse=True)[1]
    motion = np.concatenate([real_ids, real_ids.max(initial=-1) + 1 + fake_ids])
    motions = rng.permutation(motion.max() + 1)
    held = np.zeros(motion.max() + 1, bool)
    held[motions[:round(settings.validation_fraction * len(motions))]] = True
    val, train = torch.from_numpy(np.flatnonzero(held[motion])), torch.from_numpy(np.flatnonzero(~held[motion]))
    n_val = len(val)
    if len(train) == 0:
        raise ValueError("train_discriminator: nothing left to train on after the validation split")
    model = Discriminator(a)
    optimiser = torch.optim.Adam(model.parameters(), lr=settings.learning_rate, weight_decay=settings.weight_decay)
    loss_fn = nn.BCEWithLogitsLoss(reduction="none")
    # Label smoothing: targets 1 − ε and ε, so D stays uncertain where the classes overlap.
    target = y * (1 - settings.label_smoothing) + (1 - y) * settings.label_smoothing
    generator = torch.Generator().manual_seed(settings.seed)
    history = []
    from tqdm.auto import tqdm

    # Small data sets get more passes: at least min_steps gradient steps in all.
    steps_per_epoch = -(-len(train) // settings.batch_size)
    epochs_run = max(settings.epochs, -(-settings.min_steps // steps_per_epoch))
    epochs = tqdm(range(epochs_run), desc="training D", disable=not settings.progress, leave=False)
    for epoch in epochs:
        start = time.perf_counter()
        model.train()
        total = 0.0
        for batch in train[torch.randperm(len(train), generator=generator)].split(settings.batch_size):
            optimiser.zero_grad()
            loss = (loss_fn(model(x[batch]), target[batch]) * w[batch]).mean()
            loss.backward()
            optimiser.step()
            total += loss.item() * len(batch)
        record = {"epoch": epoch + 1, "train_loss": total / max(1, len(train))}
        if n_val:
            model.eval()
            with torch.no_grad():
                logits = model(x[val])
                record["val_loss"] = float((loss_fn(logits, y[val]) * w[val]).mean())
                record["val_accuracy"] = float(((logits > 0).float() == y[val]).float().mean())
                record["val_auc"] = roc_auc(logits.numpy(), y[val].numpy())
        record["seconds"] = time.perf_counter() - start
        history.append(record)
        epochs.set_postfix({k: f"{v:.3f}" for k, v in record.items() if k.startswith("val_")})
    model.eval()
    return model, history


def export_discriminator(model: Discriminator, path: str | Path, *, key_links: Sequence[str], phi: str = "neg_log",
                         resampling: str = "direction_arc_length", normalisation: str = "none",
                         edge_step: float = 0.0, roles: Sequence[str] | None = None,
                         notes: dict[str, str] | None = None) -> Path:
    """Writes the weights and what the C++ side checks them against (architecture, samples, key
    links, resampling rule, normalisation, edge step, φ) as one safetensors file, atomically;
    `roles`: the part of the body each key link plays (e.g. shoulder, elbow, wrist), so that
    DiscriminatorCost(..., roles=...) can use the network on another arm's links; `notes`: further
    metadata strings kept with them (e.g. the validation AUC)."""
    if phi not in PHIS:
        raise ValueError(f"phi must be one of {PHIS}, got {phi!r}")
    if roles is not None and (len(roles) != len(key_links) or not all(isinstance(r, str) and r for r in roles)):
        raise ValueError(f"export_discriminator: roles must name each of the {len(key_links)} key links {list(key_links)}, "
                         f"got {roles!r}")
    a = model.architecture
    metadata = {"format": FORMAT, "version": "1", "samples": str(a.samples), "width": str(a.width),
                "channels": json.dumps(list(a.channels)), "kernel": str(a.kernel), "strides": json.dumps(list(a.strides)),
                "key_links": json.dumps(list(key_links)), "resampling": resampling,
                "normalisation": normalisation, "edge_step": repr(float(edge_step)), "phi": phi,
                "multiply_adds": str(a.multiply_adds())}
    if roles is not None:
        metadata["key_roles"] = json.dumps(list(roles))
    clashes = sorted(set(notes or {}) & set(metadata))
    if clashes:
        raise ValueError(f"export_discriminator: notes may not redefine {clashes}")
    metadata.update(notes or {})
    tensors = {name: t.detach().contiguous().to(torch.float32) for name, t in model.state_dict().items()}
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.NamedTemporaryFile(dir=path.parent, suffix=".tmp", delete=False) as handle:
        temporary = Path(handle.name)
    try:
        save_file(tensors, str(temporary), metadata=metadata)
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)
    return path


def load_discriminator(path: str | Path) -> tuple[Discriminator, dict[str, str]]:
    """Reads a file written by export_discriminator: the model (eval mode) and its metadata."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no weights file at {path}")
    try:
        with safe_open(str(path), framework="pt") as handle:
            metadata = handle.metadata() or {}
            tensors = {name: handle.get_tensor(name) for name in handle.keys()}  # noqa: SIM118 (not a dict)
    except Exception as error:  # safetensors raises its own types for malformed files
        raise ValueError(f"{path}: not a readable safetensors file: {error}") from error
    if metadata.get("format") != FORMAT:
        raise ValueError(f"{path}: not an advplan discriminator (metadata 'format' is {metadata.get('format')!r})")
    architecture = Architecture(samples=int(metadata["samples"]), width=int(metadata["width"]),
                                channels=tuple(json.loads(metadata["channels"])), kernel=int(metadata["kernel"]),
                                strides=tuple(json.loads(metadata["strides"])))
    model = Discriminator(architecture)
    expected = model.state_dict()
    for name, tensor in expected.items():
        if name not in tensors:
            raise ValueError(f"{path}: tensor {name!r} is missing")
        if tuple(tensors[name].shape) != tuple(tensor.shape):
            raise ValueError(f"{path}: tensor {name!r} has shape {tuple(tensors[name].shape)}, "
                             f"expected {tuple(tensor.shape)}")
    model.load_state_dict({name: tensors[name] for name in expected})
    model.eval()
    return model, metadata


def goal_encoder(encoder, goal_configuration: np.ndarray):
    """`encoder` also seeing the goal (MotionEncoder.with_goal): the last key link's position in
    goal_configuration — a path's last state for a demonstration or a planner motion, a query's
    first goal for the planner's prefixes (a goal set made by IK to one hand pose puts the hand at
    the same place in each)."""
    q = np.asarray(goal_configuration, dtype=float)[None]
    return encoder.with_goal(encoder.key_points(q)[0, -1])


def encode_motion(encoder, path: np.ndarray, *, goal: bool = False) -> np.ndarray:
    """r of a whole joint-space motion, as a loop's D sees it: with goal, by goal_encoder(encoder,
    its last state)."""
    path = np.asarray(path, dtype=float)
    return (goal_encoder(encoder, path[-1]) if goal else encoder).encode(path)


def prefix_encodings(encoder, paths: Sequence[np.ndarray], *, key_points: bool = False, every_state: bool = False,
                     groups: bool = False, goal: bool = False) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Encodings of every prefix (2 … n states) of every path, stacked: (Σ (n_i − 1), samples, width).
    Paths are joint-space (n, dof), drawn at the encoder's edge_step, or key-point paths (n, m, 3)
    with key_points=True. every_state: also the prefixes that end between a joint-space path's
    states, at every drawn state (more samples of the same motions). groups: also return each
    sample's motion index (for train_discriminator's split by motion). goal: each path encoded by
    goal_encoder(encoder, its last state), so every prefix also sees where the whole motion ends
    (joint-space paths only; width + 3)."""
    if key_points and goal:
        raise ValueError("prefix_encodings: goal needs joint-space paths (append the goal to key-point paths yourself)")
    if key_points:
        parts = [encoder.encode_key_point_prefixes(np.asarray(p, dtype=float)) for p in paths]
    else:
        parts = [(goal_encoder(encoder, p[-1]) if goal else encoder).encode_prefixes(np.asarray(p, dtype=float),
                                                                                      every_state=every_state)
                 for p in paths]
    x = np.concatenate(parts) if parts else np.zeros((0, encoder.samples, encoder.width + (3 if goal else 0)))
    if not groups:
        return x
    return x, np.concatenate([np.full(len(part), i) for i, part in enumerate(parts)] or [np.zeros(0)]).astype(np.int64)
