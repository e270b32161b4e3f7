"""How much of a human motion's shape is predictable from its start and goal alone? A nearest-
neighbour check on the motion capture, outside the adversarial loop: for each held-out motion, the
k training motions whose start and end (elbow and wrist) lie nearest, their paths (resampled to 30
points by arc length) shifted to the motion's own ends and averaged, against the motion itself;
and the swivel angle at the goal predicted from the wrist's end position the same way. Nothing here
is a plan (the predicted paths need not keep the arm's segment lengths): it bounds what any learner
that sees only start and goal can expect, beside the straight key-point line.

    .venv/bin/python tools/human-predictability.py [--data ../shared/data/cmu-mocap] [--seed 0]
"""

from __future__ import annotations

import argparse

import numpy as np

from advplan import human_motion as H
from advplan.experiments import human as X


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

    def rms(predicted: np.ndarray) -> np.ndarray:  # (motions, key points)
        return np.sqrt((np.linalg.norm(predicted - b, axis=-1) ** 2).mean(axis=1))

    print(f"{len(a)} training, {len(b)} held-out motions (all, retargetable or not); mean (median) RMSE in m")
    line = rms(b[:, :1] + t[None] * (b[:, -1:] - b[:, :1]))
    print(f"straight key-point line:           elbow {line[:, 1].mean():.4f} ({np.median(line[:, 1]):.4f})  wrist {line[:, 2].mean():.4f}")
    ends = lambda x: np.concatenate([x[:, 0, 1:].reshape(len(x), -1), x[:, -1, 1:].reshape(len(x), -1)], axis=1)
    distance = ((ends(b)[:, None] - ends(a)[None]) ** 2).sum(-1)
    for k in (5, 20):
        nearest = np.argsort(distance, axis=1)[:, :k]
        shifted = a[nearest] + (1 - t)[None, None] * (b[:, None, :1] - a[nearest][:, :, :1]) \
            + t[None, None] * (b[:, None, -1:] - a[nearest][:, :, -1:])
        error = rms(shifted.mean(axis=1))
        print(f"{k:2d} nearest motions, ends matched: elbow {error[:, 1].mean():.4f} ({np.median(error[:, 1]):.4f})  "
              f"wrist {error[:, 2].mean():.4f}")
    length = np.linalg.norm(np.diff(b[:, :, 2], axis=1), axis=-1).sum(1) / np.linalg.norm(b[:, -1, 2] - b[:, 0, 2], axis=-1)
    print(f"wrist path length / distance: median {np.median(length):.2f}, {np.mean(length > 1.5):.0%} of motions above 1.5")
    swivel_a, swivel_b = X.swivel_angle(a[:, -1]), X.swivel_angle(b[:, -1])
    nearest = np.argsort(((b[:, -1, 2][:, None] - a[:, -1, 2][None]) ** 2).sum(-1), axis=1)[:, :X.NEIGHBOURS]
    predicted = np.arctan2(np.sin(swivel_a[nearest]).mean(1), np.cos(swivel_a[nearest]).mean(1))
    error = np.degrees(np.abs(X.wrap_angle(predicted - swivel_b)))
    print(f"swivel at the goal from the wrist's end ({X.NEIGHBOURS} nearest): mean {error.mean():.1f}°, median {np.median(error):.1f}°")


if __name__ == "__main__":
    main()
