"""The notebooks under ``notebooks/`` run, and are committed without outputs.

Every notebook is executed top to bottom in a fresh ``python3`` kernel (this Python: the
kernelspec's ``python`` resolves to ``sys.executable``) in quick mode (``IPOA_QUICK=1``), and
any cell error fails the test (nbclient raises ``CellExecutionError``). The committed files
carry no outputs, no execution counts and no metadata but the kernelspec; to strip them::

    python tests/test_notebooks.py --strip
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

import ipoa
from ipoa.experiments import EXPERIMENTS

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOK_DIR = ROOT / "notebooks"
NOTEBOOKS = sorted(NOTEBOOK_DIR.glob("*.ipynb"))
QUICK_LINE = 'QUICK = os.environ.get("IPOA_QUICK", "0") == "1"'
TIMEOUT_S = 600  # per cell


def execute(nb: nbformat.NotebookNode, path: Path, monkeypatch: pytest.MonkeyPatch) -> nbformat.NotebookNode:
    """Run ``nb`` in quick mode with ``path`` as the kernel's working directory."""
    monkeypatch.setenv("IPOA_QUICK", "1")  # inherited by the kernel; restored after the test
    # The kernel imports the same ipoa as these tests: under `python -m pytest` that is the
    # checkout (first on sys.path), not the copy pip installed into site-packages.
    package_root = str(Path(ipoa.__file__).resolve().parents[1])
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(filter(None, [package_root, os.environ.get("PYTHONPATH")])))
    client = NotebookClient(nb, timeout=TIMEOUT_S, kernel_name="python3", resources={"metadata": {"path": str(path)}})
    return client.execute()


def test_every_notebook_is_there():
    names = {p.name for p in NOTEBOOKS}
    assert {"quickstart.ipynb", "urdf_arms.ipynb"} <= names
    # one notebook per experiment: some notebook calls each experiment module's run()
    sources = {p.name: p.read_text(encoding="utf-8") for p in NOTEBOOKS}
    for key, module in EXPERIMENTS.items():
        call = f"{module.__name__.rsplit('.', 1)[1]}.run("
        assert any(call in text for text in sources.values()), f"no notebook runs experiment {key} ({call}...)"


def test_kernel_is_this_python(tmp_path, monkeypatch):
    cell = nbformat.v4.new_code_cell("import os, sys, ipoa\nprint(sys.executable)\nprint(ipoa.__file__)\nprint(os.environ['IPOA_QUICK'])")
    nb = execute(nbformat.v4.new_notebook(cells=[cell]), tmp_path, monkeypatch)
    text = "".join(o.get("text", "") for o in nb.cells[0].outputs if o.output_type == "stream")
    executable, package, quick = text.split()
    assert Path(executable).resolve() == Path(sys.executable).resolve()
    assert Path(package).resolve() == Path(ipoa.__file__).resolve()
    assert quick == "1"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs_in_quick_mode(path, tmp_path, monkeypatch):
    nb = nbformat.read(path, as_version=4)
    execute(nb, tmp_path, monkeypatch)  # raises CellExecutionError on any error
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs if o.output_type == "error"]
    assert not errors


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_is_committed_clean(path):
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    hint = f"{path.name}: strip it with `python tests/test_notebooks.py --strip`"
    assert set(nb.metadata) <= {"kernelspec"}, f"{hint} (notebook metadata {sorted(nb.metadata)})"
    assert nb.metadata.get("kernelspec", {}).get("name") == "python3", hint
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [], f"{hint} (a cell has outputs)"
            assert cell.execution_count is None, f"{hint} (a cell has an execution count)"
        assert "execution" not in cell.metadata, f"{hint} (a cell has execution timings)"
    # What the notebook shows comes first; then the quick-mode switch.
    assert nb.cells[0].cell_type == "markdown" and nb.cells[0].source.startswith("# "), path.name
    first_code = next(c for c in nb.cells if c.cell_type == "code")
    assert QUICK_LINE in first_code.source, f"{path.name}: the first code cell must set {QUICK_LINE}"


def strip(path: Path) -> None:
    """Remove outputs, execution counts and metadata other than the kernelspec, in place."""
    nb = nbformat.read(path, as_version=4)
    nb.metadata = {"kernelspec": nb.metadata.get("kernelspec") or {"name": "python3", "display_name": "Python 3", "language": "python"}}
    for cell in nb.cells:
        if cell.cell_type == "code":
            cell.outputs = []
            cell.execution_count = None
        for key in ("execution", "collapsed", "scrolled", "ExecuteTime"):
            cell.metadata.pop(key, None)
    nbformat.write(nb, path)


if __name__ == "__main__":
    if sys.argv[1:] != ["--strip"]:
        sys.exit("usage: python tests/test_notebooks.py --strip")
    for notebook in NOTEBOOKS:
        strip(notebook)
        print("stripped", notebook.relative_to(ROOT))
