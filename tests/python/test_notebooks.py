"""Every notebook under notebooks/ runs from top to bottom, and is committed with its outputs
(`make notebooks` executes them in place), so that it shows what it does where it is read."""

from __future__ import annotations

from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = sorted((Path(__file__).resolve().parents[2] / "notebooks").glob("*.ipynb"))


def output_kinds(cell) -> list[str]:
    """What a code cell shows, in order: stream names, 'image/png', 'text/html', 'text/plain'."""
    kinds = []
    for output in cell.outputs:
        if output["output_type"] == "stream":
            kinds.append(output["name"])
        elif output["output_type"] in ("display_data", "execute_result"):
            data = output.get("data", {})
            kinds.append(next((k for k in ("image/png", "text/html", "text/plain") if k in data), "other"))
        else:
            kinds.append(output["output_type"])  # 'error'
    # Progress bars write to stderr a varying number of times; what matters is that they do.
    return sorted(set(kinds))


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs_and_shows_what_it_was_committed_with(path: Path, tmp_path: Path) -> None:
    """Run from the top, every code cell raises nothing (nbclient stops at the first error) and
    shows the kinds of output it was committed with: a cell whose figure or printout went missing,
    or that printed a warning it did not before, fails."""
    committed = nbformat.read(path, as_version=4)
    notebook = nbformat.read(path, as_version=4)
    NotebookClient(notebook, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}).execute()
    for i, (before, after) in enumerate(zip(committed.cells, notebook.cells, strict=True)):
        if after.cell_type == "code":
            assert "error" not in output_kinds(after), f"{path.name}: cell {i} raised"
            assert output_kinds(after) == output_kinds(before), f"{path.name}: cell {i} shows other outputs than committed"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_is_committed_with_its_outputs(path: Path) -> None:
    notebook = nbformat.read(path, as_version=4)
    silent = [i for i, cell in enumerate(notebook.cells) if cell.cell_type == "code" and not cell.outputs
              and not cell.source.lstrip().startswith(("import", "from"))]
    assert not silent, f"{path.name}: code cells {silent} have no outputs; run `make notebooks`"
    assert any(o.get("output_type") == "display_data" and "image/png" in o.get("data", {})
               for cell in notebook.cells if cell.cell_type == "code" for o in cell.outputs), f"{path.name}: no figure"
