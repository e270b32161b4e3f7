"""docs/design.md is what people who change advplan read first: every file or folder it names
exists, so that a move or a rename that forgets it fails here."""

from __future__ import annotations

import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
#: Where design.md's short names are relative to (`experiments/suite.py`, `simd/dispatch.hpp`, …).
ROOTS = (REPO, REPO / "docs", REPO / "tools", REPO / "python" / "advplan", REPO / "cpp" / "src", REPO / "cpp" / "include",
         REPO / "cpp" / "include" / "advplan")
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
        elif (root / name).exists() or (root / f"{name}.py").is_file():  # a file, or a module: experiments/suite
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
    assert not exists("experiments/gone.py") and not exists("experiments/gone") and exists("experiments/sphere")


def slug(header: str) -> str:
    """GitHub's anchor of a header: lower case, punctuation dropped, spaces to hyphens."""
    return re.sub(r"[^\w\- ]", "", header.strip().lower()).replace(" ", "-")


def test_every_link_in_the_readme_and_docs_resolves() -> None:
    """The README and the pages under docs/ link to each other and to the repository's files: each
    relative link's file exists, and a link to a header names one the page has."""
    pages = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md")), REPO / "benchmarks" / "README.md"]
    broken = []
    for page in pages:
        for target in re.findall(r"\]\(([^)\s]+)\)", page.read_text()):
            if re.match(r"^(https?:|mailto:)", target):
                continue
            file, _, anchor = target.partition("#")
            resolved = (page.parent / file).resolve() if file else page
            if not resolved.exists():
                broken.append(f"{page.name}: {target}")
            elif anchor and resolved.suffix == ".md":
                headers = [slug(line.lstrip("#")) for line in resolved.read_text().splitlines() if line.startswith("#")]
                if anchor not in headers:
                    broken.append(f"{page.name}: {target} (no such header)")
    assert not broken, broken
    assert slug("## Building: portable by default".lstrip("#")) == "building-portable-by-default"


def test_the_guides_python_blocks_run_and_do_what_their_comments_say() -> None:
    """docs/guide.md's examples, from the page itself, each in a namespace of its own."""
    import time

    import advplan

    blocks = re.findall(r"^```python\n(.*?)^```", (REPO / "docs" / "guide.md").read_text(), flags=re.MULTILINE | re.DOTALL)
    assert blocks
    for number, block in enumerate(blocks, start=1):
        names: dict = {"__name__": "guide"}
        started = time.perf_counter()
        exec(compile(block, f"docs/guide.md python block {number}", "exec"), names)  # noqa: S102
        if "token" in names:  # the stopping example: stopped with a path, long before its 60 s
            result = names["result"]
            assert result.stopped and result.status == advplan.PlanStatus.exact and time.perf_counter() - started < 30


def test_the_readmes_summary_quotes_the_committed_json() -> None:
    """The figures of the README's "Where it stands" come from the committed results (docs/results,
    benchmarks/results), formatted as the README writes them: a rerun that changes them fails here
    until the README says the new ones. (The sphere's are checked in test_sphere.py, the tables in
    each study's own test.)"""
    import json

    readme = (REPO / "README.md").read_text()
    summary = readme.split("## Quick start", 1)[0]

    def load(path: str):
        return json.loads((REPO / path).read_text())

    human = load("docs/results/human/results.json")
    last = human["iterations"][-1]
    quoted = [f"22.1° to {last['swivel_error_deg']:.1f} ± {last['swivel_error_sd_deg']:.1f}° at iteration {last['iteration']}"
              .replace("22.1", f"{human['baselines']['naive']['swivel_error_deg']:.1f}"),
              f"{last['unseen_subjects']['swivel_error_deg']:.1f}° on two subjects never trained on)",
              f"data-driven posture rule ({human['baselines']['nearest_demonstrations']['swivel_error_deg']:.1f}°)",
              f"the elbow RMSE along the path ({last['rmse_elbow_m']:.3f} m)",
              f"straight joint line's ({human['baselines']['straight_line']['rmse_elbow_m']:.3f} m)"]
    suite = load("docs/results/suite/results.json")
    ends = sorted((s["iterations"][-1]["training"]["rate"], s["iterations"][0]["training"]["rate"]) for s in suite["scenes"])
    (worst_last, worst_naive), (best_last, best_naive) = ends[0], ends[-1]
    quoted.append(f"({100 * best_naive:.0f} → {100 * best_last:.0f} % at best, {100 * worst_naive:.0f} → {100 * worst_last:.0f} % at worst)")
    planners = load("benchmarks/results/planners.json")["summary"]
    ours = planners["human_arm_cost_at_1s_advplan"]
    quoted += [f"reaches {ours / planners['human_arm_cost_at_1s_ompl_rrtstar']:.2f}× the path",
               f"and {ours / planners['human_arm_cost_at_1s_ompl_bitstar']:.2f}× BIT*'s on the arm",
               (f"at {planners['human_arm_iterations_per_s_advplan'] / planners['human_arm_iterations_per_s_ompl_rrtstar']:.1f}× "
               "RRTstar's iterations per second")]
    worst = [r["worst_ms"] for r in load("benchmarks/results/stopping.json")["rows"] if "worst_ms" in r]
    quoted.append(f"a plan stops {min(worst):.0f}–{max(worst):.0f} ms after")
    flat = " ".join(summary.split())  # the README wraps its lines anywhere
    missing = [q for q in quoted if q not in flat]
    assert not missing, f"README.md's summary does not say what the committed JSON does: {missing}"


def test_the_api_reference_builds_with_the_extensions_types(tmp_path: Path) -> None:
    """`make docs`: a page per module the tool lists, the C++ classes with their stubs' signatures,
    the lazy names of the top-level package resolved, and no module pdoc could not find."""
    import html
    import subprocess
    import sys

    done = subprocess.run([sys.executable, str(REPO / "tools" / "api-docs.py"), str(tmp_path)], capture_output=True,
                          text=True, check=False, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "Cannot find spec" not in done.stderr and "does not resolve" not in done.stderr, done.stderr[-3000:]
    namespace: dict = {}
    exec(compile((REPO / "tools" / "api-docs.py").read_text(), "api-docs.py", "exec"), namespace)  # noqa: S102
    for module in namespace["MODULES"]:
        assert (tmp_path / f"{module.replace('.', '/')}.html").is_file(), module

    def text(page: str) -> str:
        return " ".join(html.unescape(re.sub(r"<[^>]+>", " ", (tmp_path / page).read_text())).split())

    model = text("advplan/_core/model.html")
    assert "def from_urdf_file ( path : str , * , base_link : str = '' ," in model  # the stub's annotations
    assert "Load a URDF file." in model  # pybind11's docstring
    top = text("advplan.html")
    assert all(name in top for name in ("def learn (", "class LearnedModel", "class RrtStar"))


def test_the_fuzzing_table_is_the_committed_json() -> None:
    """docs/reliability.md's fuzzing table says what docs/results/fuzz.json (make fuzz) recorded."""
    import json

    from conftest import fuzz_runner

    page = (REPO / "docs" / "reliability.md").read_text()
    report = json.loads((REPO / "docs" / "results" / "fuzz.json").read_text())
    for line in fuzz_runner().table(report["targets"]).splitlines():  # what make fuzz prints for this page
        assert line in page, f"docs/reliability.md lacks the row {line}"
