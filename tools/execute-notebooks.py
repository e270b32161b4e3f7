"""Executes notebooks in place, keeping their outputs, so that the committed notebooks show what they
do (on the web, without running them): `make notebooks`. The test suite executes them again
(tests/python/test_notebooks.py) and checks that the committed ones carry their outputs."""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import nbformat
from nbclient import NotebookClient

for path in sys.argv[1:] or sorted(str(p) for p in Path("notebooks").glob("*.ipynb")):
    notebook = nbformat.read(path, as_version=4)
    with tempfile.TemporaryDirectory() as scratch:  # the notebooks' working folder: nothing lands in the repository
        NotebookClient(notebook, timeout=900, kernel_name="python3", resources={"metadata": {"path": scratch}}).execute()
    nbformat.write(notebook, path)
    print(f"executed {path}")
