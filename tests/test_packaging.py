"""An installed wheel (not only a source checkout) carries and finds the built-in robots."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    pytest.importorskip("hatchling", reason="building the wheel needs hatchling (pip install '.[test]')")
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(out), str(ROOT)],
        check=True,
        capture_output=True,
    )
    (path,) = out.glob("ipoa-*.whl")
    return path


def test_wheel_contains_robots_and_scenes(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    for required in ("ipoa/robot_data/ipoa6.urdf", "ipoa/robot_data/ipoa6.json", "ipoa/scenes/paper-one.json", "ipoa/py.typed"):
        assert required in names, required


def test_installed_wheel_loads_ipoa6_outside_the_checkout(wheel, tmp_path):
    target = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(target), str(wheel)], check=True, capture_output=True)
    code = (
        "import ipoa, ipoa.robots as r; "
        f"assert ipoa.__file__.startswith({str(target)!r}), ipoa.__file__; "
        "print(r.robots_dir()); print(ipoa.load_arm('ipoa6').dof)"
    )
    result = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env={"PYTHONPATH": str(target), "PATH": ""}, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    folder, dof = result.stdout.split()
    assert folder.startswith(str(target)) and folder.endswith("robot_data")
    assert dof == "6"


def test_the_scene_format_copy_is_the_shared_contract():
    """docs/scene-format.md is the copy a reader of this repository finds; where the shared
    original is present (the project's machines), the two must not drift apart."""
    from pathlib import Path

    copy = Path(__file__).resolve().parents[1] / "docs" / "scene-format.md"
    shared = Path(__file__).resolve().parents[2] / "shared" / "scene-format.md"
    assert copy.is_file() and "# Scene and result files (format 1)" in copy.read_text()
    if shared.is_file():
        assert copy.read_text() == shared.read_text()
