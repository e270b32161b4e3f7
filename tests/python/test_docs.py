"""docs/design.md is what people who change advplan read first: every file or folder it names
exists, so that a move or a rename that forgets it fails here."""

from __future__ import annotations

import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
#: Where design.md's short names are relative to (`experiments/suite.py`, `simd/dispatch.hpp`, …).
ROOTS = (REPO, REPO / "python" / "advplan", REPO / "cpp" / "src", REPO / "cpp" / "include", REPO / "cpp" / "include" / "advplan")
PATH_LIKE = re.compile(r"^[\w.*<>-]+(/[\w.*<>-]*)+$|^[\w-]+\.(py|cpp|hpp|md|json|toml|txt|sh)$")


def named_paths(text: str) -> list[str]:
    """Code spans that look like paths: with a slash, or a file name with a known extension."""
    spans = re.findall(r"`([^`\s]+)`", text)
    return [s for s in spans if PATH_LIKE.match(s) and not s.startswith(("http", "advplan."))]


def exists(name: str) -> bool:
    if "<" in name:  # a pattern: cpp/src/<area>/ — its fixed prefix must exist
        name = name.split("<", 1)[0]
    for root in ROOTS:
        if "*" in name:
            if list(root.glob(name)):
                return True
        elif (root / name).exists():
            return True
    return False


def test_every_path_design_md_names_exists() -> None:
    text = (REPO / "docs" / "design.md").read_text()
    names = named_paths(text)
    assert len(names) >= 15, names  # the check still finds what it checks
    missing = [n for n in names if not exists(n)]
    assert not missing, f"docs/design.md names paths that do not exist: {missing}"


def test_the_path_check_can_fail() -> None:
    assert named_paths("see `cpp/src/planning/rrt_star.cpp` and `experiments/gone.py`, not `RrtStar`") == [
        "cpp/src/planning/rrt_star.cpp", "experiments/gone.py"]
    assert exists("cpp/src/planning/rrt_star.cpp") and exists("experiments/suite.py") and exists("cpp/src/<area>/")
    assert not exists("experiments/gone.py")
