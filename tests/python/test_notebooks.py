"""Every notebook under notebooks/ runs from top to bottom, and is committed with its outputs
(`make notebooks` executes them in place), so that it shows what it does where it is read."""

from __future__ import annotations

from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = sorted((Path(__file__).resolve().parents[2] / "notebooks").glob("*.ipynb"))


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs(path: Path, tmp_path: Path) -> None:
    notebook = nbformat.read(path, as_version=4)
    NotebookClient(notebook, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}).execute()


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_is_committed_with_its_outputs(path: Path) -> None:
    notebook = nbformat.read(path, as_version=4)
    silent = [i for i, cell in enumerate(notebook.cells) if cell.cell_type == "code" and not cell.outputs
              and not cell.source.lstrip().startswith(("import", "from"))]
    assert not silent, f"{path.name}: code cells {silent} have no outputs; run `make notebooks`"
    assert any(o.get("output_type") == "display_data" and "image/png" in o.get("data", {})
               for cell in notebook.cells if cell.cell_type == "code" for o in cell.outputs), f"{path.name}: no figure"
