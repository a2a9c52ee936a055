"""The house rules, checked: the layers and no import cycle (import-linter, configured in
pyproject.toml), and ruff clean."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], cwd=ROOT, capture_output=True, text=True, timeout=300)


def test_the_layers_hold_and_no_package_has_an_import_cycle():
    pytest.importorskip("importlinter")
    proc = _run("-c", "import sys; from importlinter.cli import lint_imports_command; sys.exit(lint_imports_command())", "--no-cache")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "0 broken" in proc.stdout and "2 kept" in proc.stdout, proc.stdout


def test_an_upward_import_breaks_the_contract(tmp_path):
    """The contract is not vacuous: a copy of the package where the model imports the planner
    fails it (both the layers and the cycle check)."""
    pytest.importorskip("importlinter")
    import shutil

    copy = tmp_path / "src"
    shutil.copytree(ROOT / "ipoa", copy / "ipoa", ignore=shutil.ignore_patterns("__pycache__", "robot_data"))
    shutil.copy(ROOT / "pyproject.toml", copy / "pyproject.toml")
    capsules = copy / "ipoa" / "model" / "capsules.py"
    capsules.write_text(capsules.read_text() + "\nfrom ..planning import problem as _upward  # noqa: E402,F401\n")
    proc = subprocess.run(
        [sys.executable, "-c", "import sys; from importlinter.cli import lint_imports_command; sys.exit(lint_imports_command())", "--no-cache"],
        cwd=copy,
        capture_output=True,
        text=True,
        timeout=300,
        env={"PYTHONPATH": str(copy), "PATH": ""},
    )
    assert proc.returncode != 0, proc.stdout
    assert "ipoa.model is not allowed to import ipoa.planning" in proc.stdout, proc.stdout
    assert "ipoa.model.capsules -> ipoa.planning.problem" in proc.stdout, proc.stdout


def test_ruff_lint_and_format_are_clean():
    """The ruff rules configured in pyproject.toml (pyflakes, pycodestyle, import order,
    Google docstrings, pyupgrade, bugbear), and its formatting, on the package and the tests."""
    pytest.importorskip("ruff")
    lint = _run("-m", "ruff", "check", "--no-cache", "ipoa", "tests")
    assert lint.returncode == 0, lint.stdout + lint.stderr
    form = _run("-m", "ruff", "format", "--check", "--no-cache", "ipoa", "tests")
    assert form.returncode == 0, form.stdout + form.stderr
