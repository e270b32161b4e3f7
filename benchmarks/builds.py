"""The portable build (x86-64-v2, the discriminator's convolutions dispatched at run time) beside a
-march=native build of the same source, in one run: forward kinematics, collision checks, the
discriminator's forward pass and RRT* iterations per second, one thread. The native build is made
in build/native (a few minutes the first time) and imported from a staging folder beside the
editable install, each build measured in its own process, alternately, best of the rounds.

    python benchmarks/builds.py [--rounds N]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

from _results import write

REPO = Path(__file__).resolve().parents[1]
DEV_BUILD = REPO / "build" / "dev"
NATIVE_BUILD = REPO / "build" / "native"
STAGE = NATIVE_BUILD / "stage"

#: Measured in a child process (one build per process): items per second, best of `repeats`.
MEASURE = r"""
import json, time, sys
import numpy as np
import advplan
from advplan import discriminator as D

def rate(fn, items, repeats=5):
    best = 0.0
    for _ in range(repeats):
        start = time.perf_counter(); fn(); best = max(best, items / (time.perf_counter() - start))
    return best

arm = advplan.human_arm()
world = advplan.CollisionWorld(arm)
world.add_obstacle("sphere", advplan.Shape.sphere(0.1), np.array([0.45, -0.18, 0.34]))  # the README's scene
q = np.random.default_rng(0).uniform(arm.lower_limits, arm.upper_limits, (20000, arm.dof))
model = D.Discriminator()
path = D.export_discriminator(model, sys.argv[1], key_links=["shoulder", "elbow", "hand"])
network = advplan.DiscriminatorNetwork.load(str(path))
x = np.random.default_rng(1).normal(size=(64, 30, 6)).astype(np.float32)
problem = advplan.PlanningProblem(world, np.array([1.2, 0.3, 0, 0.3, 0, 0, 0]), np.array([0.1, 1.8, 0, 0.8, 0, 0, 0]))
settings = advplan.RrtStarSettings(max_iterations=4000, range=0.5, resolution=0.02, seed=1)
assert advplan.RrtStar(settings).solve(problem).status == advplan.PlanStatus.exact
print(json.dumps({
    "module": advplan._core.__file__,
    "kernel": network.kernel,
    "fk_batch_per_s": rate(lambda: arm.forward_kinematics(q), len(q)),
    "checks_batch_per_s": rate(lambda: world.is_valid(q), len(q)),
    "discriminator_batch64_per_s": rate(lambda: [network.forward(x) for _ in range(200)], 200 * len(x)),
    "rrt_star_iterations_per_s": rate(lambda: advplan.RrtStar(settings).solve(problem), settings.max_iterations, repeats=3),
}))
"""
FIGURES = ("fk_batch_per_s", "checks_batch_per_s", "discriminator_batch64_per_s", "rrt_star_iterations_per_s")


def build_native() -> Path:
    """The extension built with ADVPLAN_NATIVE=ON in build/native, staged as an `advplan` package
    (the source tree's modules, linked, with the native _core) in build/native/stage."""
    import pybind11

    suffix = sysconfig.get_config_var("EXT_SUFFIX")
    module = NATIVE_BUILD / f"_core{suffix}"
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"}
    subprocess.run(["cmake", "-S", str(REPO), "-B", str(NATIVE_BUILD), "-G", "Ninja", "-DCMAKE_BUILD_TYPE=Release",
                    "-DADVPLAN_NATIVE=ON", f"-Dpybind11_DIR={pybind11.get_cmake_dir()}", f"-DPython_EXECUTABLE={sys.executable}"],
                   check=True, env=env, stdout=subprocess.DEVNULL)
    subprocess.run(["cmake", "--build", str(NATIVE_BUILD), "--target", "_core", "--parallel"], check=True, env=env)
    package = STAGE / "advplan"
    shutil.rmtree(package, ignore_errors=True)
    package.mkdir(parents=True)
    for item in (REPO / "python" / "advplan").iterdir():
        if not item.name.startswith("_core"):
            (package / item.name).symlink_to(item)
    shutil.copy2(module, package / module.name)
    return STAGE


def measure(stage: Path | None, scratch: Path) -> dict:
    """The figures of one build: the editable (portable) install, or the staged native build."""
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    if stage is not None:  # the editable install's finder steps aside for this build tree
        env.update(PYTHONPATH=str(stage), SKBUILD_EDITABLE_SKIP=str(DEV_BUILD))
    out = subprocess.run([sys.executable, "-c", MEASURE, str(scratch / "d.safetensors")], check=True, env=env,
                         capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=3, help="alternate rounds per build (best kept)")
    args = parser.parse_args()
    stage = build_native()
    scratch = NATIVE_BUILD / "scratch"
    scratch.mkdir(exist_ok=True)
    best: dict[str, dict] = {}
    for _ in range(args.rounds):  # alternately, so that a noisy spell hits both builds
        for name, where in (("portable", None), ("native", stage)):
            figures = measure(where, scratch)
            kept = best.setdefault(name, figures)
            for figure in FIGURES:
                kept[figure] = max(kept[figure], figures[figure])
    if not best["native"]["module"].startswith(str(STAGE)) or best["portable"]["module"].startswith(str(STAGE)):
        raise RuntimeError(f"the builds were not kept apart: {best['portable']['module']}, {best['native']['module']}")
    rows = []
    print(f"{'figure':<30} {'portable':>12} {'native':>12} {'portable/native':>16}")
    for figure in FIGURES:
        portable, native = best["portable"][figure], best["native"][figure]
        rows.append({"figure": figure, "portable": portable, "native": native, "ratio": portable / native})
        print(f"{figure:<30} {portable:>12,.0f} {native:>12,.0f} {portable / native:>16.3f}")
    print(f"kernels: portable {best['portable']['kernel']}, native {best['native']['kernel']}")
    write("builds", rows, {"rounds": args.rounds, "kernels": {k: v["kernel"] for k, v in best.items()},
                           "modules": {k: v["module"] for k, v in best.items()}})


if __name__ == "__main__":
    main()
