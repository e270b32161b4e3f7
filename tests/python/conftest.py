from __future__ import annotations

import os
from pathlib import Path

import pytest

import advplan

REPO = Path(__file__).resolve().parents[2]

# tools/test-sanitize.sh sets this: the tests must then run against the sanitized build, never
# silently against the regular one.
if os.environ.get("ADVPLAN_EXPECT_SANITIZED") and "sanitize" not in advplan._core.__file__:
    raise RuntimeError(f"ADVPLAN_EXPECT_SANITIZED is set but advplan._core was loaded from {advplan._core.__file__}")


def fuzz_runner():
    """tests/fuzz/run.py (`make fuzz`) as a module, for the tests of what it computes and prints."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("fuzz_run", REPO / "tests" / "fuzz" / "run.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def with_ctrl_c(argv: list[str]) -> list[str]:
    """The command line for a Python child that a test sends Ctrl-C (`argv`: a script and its
    arguments, or "-m", a module and its arguments), with SIGINT raising KeyboardInterrupt whatever
    the runner's disposition: a runner started in the background by a shell without job control
    ignores SIGINT, its children inherit that, and Python then leaves it ignored (how a sanitizer run
    started that way failed every Ctrl-C test)."""
    import sys

    prelude = ("import runpy, signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
               "module = sys.argv[1] == '-m'; sys.argv = sys.argv[2:] if module else sys.argv[1:]; "
               "runpy.run_module(sys.argv[0], run_name='__main__', alter_sys=True) if module "
               "else runpy.run_path(sys.argv[0], run_name='__main__')")
    return [sys.executable, "-c", prelude, *argv]


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """../shared/data beside the repository (override: ADVPLAN_SHARED_DATA)."""
    path = Path(os.environ.get("ADVPLAN_SHARED_DATA", REPO.parent / "shared" / "data"))
    if not (path / "robots").is_dir():
        pytest.fail(f"shared data not found at {path}; set ADVPLAN_SHARED_DATA")
    return path


@pytest.fixture(scope="session")
def wheel(tmp_path_factory) -> Path:
    """advplan's wheel, built once per test session from the source tree (as `pip wheel .` builds it)."""
    import subprocess
    import sys

    out = tmp_path_factory.mktemp("wheel")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-build-isolation", "--no-deps", "-q", "-w", str(out), str(REPO)],
                   check=True)
    (built,) = out.glob("advplan-*.whl")
    return built


@pytest.fixture(scope="session")
def arm() -> advplan.RobotModel:
    return advplan.human_arm()


@pytest.fixture(scope="session")
def panda(shared_data: Path) -> advplan.RobotModel:
    return advplan.panda(shared_data / "robots" / "panda")


@pytest.fixture(scope="session")
def iiwa(shared_data: Path) -> advplan.RobotModel:
    return advplan.kuka_iiwa(shared_data / "robots" / "kuka_iiwa")


#: The CPU flags of each x86-64 micro-architecture level (the psABI's list; /proc/cpuinfo's names).
X86_64_LEVELS = {
    "v2": {"cx16", "lahf_lm", "popcnt", "sse4_1", "sse4_2", "ssse3"},
    "v3": {"avx", "avx2", "bmi1", "bmi2", "f16c", "fma", "abm", "movbe", "xsave"},
    "v4": {"avx512f", "avx512bw", "avx512cd", "avx512dq", "avx512vl"},
}


def levels_of(flags: set[str]) -> set[str]:
    """The levels a CPU with these flags runs (each needs the one below)."""
    levels: set[str] = set()
    for level in ("v2", "v3", "v4"):
        if not X86_64_LEVELS[level] <= flags:
            break
        levels.add(level)
    return levels


@pytest.fixture(scope="session")
def cpu_levels() -> set[str]:
    """The x86-64 levels this machine's CPU runs, read from /proc/cpuinfo (independent of the
    dispatcher, whose choice the kernel tests check against it)."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        pytest.skip("no /proc/cpuinfo")
    flags = next((line.split(":", 1)[1].split() for line in text.splitlines() if line.startswith("flags")), [])
    return levels_of(set(flags))
