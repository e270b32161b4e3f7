"""How much of a human motion's shape is predictable from its start and goal alone? A nearest-
neighbour check on the motion capture, outside the adversarial loop: for each held-out motion, the
k training motions whose start and end (elbow and wrist) lie nearest, their paths (resampled to 30
points by arc length) shifted to the motion's own ends and averaged, against the motion itself;
and the swivel angle at the goal predicted from the wrist's end position the same way; then a
regression: a small network fitted on the training motions to map the ends to the path (its
departure from the straight key-point line), with the elbow's end given (configuration goals) or
not (hand goals: only the wrist's end). RMSE is minimised by the conditional mean, so a well-fitted
regression estimates the smallest RMSE that anything seeing only start and goal can reach — a
planner imitating people included. Nothing here is a plan (the predicted paths need not keep the
arm's segment lengths), beside the straight key-point line.

    .venv/bin/python tools/human-predictability.py [--data ../shared/data/cmu-mocap] [--seed 0]
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from advplan import human_motion as H
from advplan.experiments import human as X


def rms(predicted: np.ndarray, actual: np.ndarray) -> np.ndarray:
    """RMSE over the path (motions, points, key points, 3) → (motions, key points), metres."""
    return np.sqrt((np.linalg.norm(predicted - actual, axis=-1) ** 2).mean(axis=1))


def key_point_line(start: np.ndarray, end: np.ndarray, points: int) -> np.ndarray:
    """Each key point straight from start to end (motions, key points, 3) in `points` steps."""
    t = np.linspace(0, 1, points)[None, :, None, None]
    return start[:, None] + t * (end[:, None] - start[:, None])


def regression(a: np.ndarray, b: np.ndarray, elbow_end: bool, seed: int) -> np.ndarray:
    """RMSE (motions, [elbow, wrist]) of the held-out motions b against their paths predicted by an
    MLP fitted on the training motions a from the start's elbow and wrist and the goal's wrist (and
    elbow, with elbow_end): the straight key-point line (the elbow held at its start without
    elbow_end) plus a predicted departure. The epochs are chosen on a fifth of the training motions,
    then it is refitted on all."""
    def inputs(x):
        end = x[:, -1, 1:] if elbow_end else x[:, -1, 2:]
        return np.concatenate([x[:, 0, 1:].reshape(len(x), -1), end.reshape(len(x), -1)], axis=1)

    def line(x):  # from what the inputs give: the elbow's end only when both ends are given
        end = x[:, -1, 1:].copy()
        if not elbow_end:
            end[:, 0] = x[:, 0, 1]
        return key_point_line(x[:, 0, 1:], end, x.shape[1])

    def fit(x, epochs, check=None):
        torch.manual_seed(seed)
        features, target = torch.tensor(inputs(x), dtype=torch.float32), torch.tensor(
            (x[:, :, 1:] - line(x)).reshape(len(x), -1), dtype=torch.float32)
        model = torch.nn.Sequential(torch.nn.Linear(features.shape[1], 256), torch.nn.ReLU(), torch.nn.Linear(256, 256),
                                    torch.nn.ReLU(), torch.nn.Linear(256, target.shape[1]))
        optimiser = torch.optim.Adam(model.parameters(), lr=1e-3, weight_decay=1e-4)
        generator = torch.Generator().manual_seed(seed)
        scores = []
        for _ in range(epochs):
            for batch in torch.randperm(len(x), generator=generator).split(64):
                optimiser.zero_grad()
                torch.nn.functional.mse_loss(model(features[batch]), target[batch]).backward()
                optimiser.step()
            if check is not None:
                scores.append(rms(predict(model, check), check[:, :, 1:])[:, 0].mean())
        return model, scores

    def predict(model, x):
        with torch.no_grad():
            departure = model(torch.tensor(inputs(x), dtype=torch.float32)).numpy().reshape(len(x), -1, 2, 3)
        return line(x) + departure

    torch.set_num_threads(1)  # a thread count splits reductions differently: one seed, one fit
    order = np.random.default_rng(seed).permutation(len(a))
    held = order[: len(a) // 5]
    _, scores = fit(a[order[len(a) // 5:]], 150, check=a[held])
    model, _ = fit(a, int(np.argmin(scores)) + 1)
    return rms(predict(model, b), b[:, :, 1:])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--data", default="../shared/data/cmu-mocap")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    settings = X.HumanSettings(seed=args.seed)
    experiment = X.HumanExperiment(settings, args.data, "/nonexistent")
    motions = H.load_arm_motions(args.data, settings.motion, progress=False)
    train, test = X.split_trials(motions, settings.test_fraction, settings.seed)

    def resampled(indices) -> np.ndarray:
        return np.array([X.resample_by_arc_length(experiment.scaled(motions.points[i]), 30) for i in indices])

    a, b = resampled(train), resampled(test)
    t = np.linspace(0, 1, 30)[:, None, None]

    print(f"{len(a)} training, {len(b)} held-out motions (all, retargetable or not); mean (median) RMSE in m")
    line = rms(key_point_line(b[:, 0], b[:, -1], 30), b)
    print(f"straight key-point line:           elbow {line[:, 1].mean():.4f} ({np.median(line[:, 1]):.4f})  wrist {line[:, 2].mean():.4f}")
    ends = lambda x: np.concatenate([x[:, 0, 1:].reshape(len(x), -1), x[:, -1, 1:].reshape(len(x), -1)], axis=1)
    distance = ((ends(b)[:, None] - ends(a)[None]) ** 2).sum(-1)
    for k in (5, 20):
        nearest = np.argsort(distance, axis=1)[:, :k]
        shifted = a[nearest] + (1 - t)[None, None] * (b[:, None, :1] - a[nearest][:, :, :1]) \
            + t[None, None] * (b[:, None, -1:] - a[nearest][:, :, -1:])
        error = rms(shifted.mean(axis=1), b)
        print(f"{k:2d} nearest motions, ends matched: elbow {error[:, 1].mean():.4f} ({np.median(error[:, 1]):.4f})  "
              f"wrist {error[:, 2].mean():.4f}")
    for name, elbow_end in (("start and goal (elbow, wrist)", True), ("start, wrist's goal only   ", False)):
        error = regression(a, b, elbow_end, args.seed)
        print(f"regression from {name}: elbow {error[:, 0].mean():.4f} ({np.median(error[:, 0]):.4f})  "
              f"wrist {error[:, 1].mean():.4f}")
    length = np.linalg.norm(np.diff(b[:, :, 2], axis=1), axis=-1).sum(1) / np.linalg.norm(b[:, -1, 2] - b[:, 0, 2], axis=-1)
    print(f"wrist path length / distance: median {np.median(length):.2f}, {np.mean(length > 1.5):.0%} of motions above 1.5")
    swivel_a, swivel_b = X.swivel_angle(a[:, -1]), X.swivel_angle(b[:, -1])
    nearest = np.argsort(((b[:, -1, 2][:, None] - a[:, -1, 2][None]) ** 2).sum(-1), axis=1)[:, :X.NEIGHBOURS]
    predicted = np.arctan2(np.sin(swivel_a[nearest]).mean(1), np.cos(swivel_a[nearest]).mean(1))
    error = np.degrees(np.abs(X.wrap_angle(predicted - swivel_b)))
    print(f"swivel at the goal from the wrist's end ({X.NEIGHBOURS} nearest): mean {error.mean():.1f}°, median {np.median(error):.1f}°")


if __name__ == "__main__":
    main()
