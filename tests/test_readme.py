"""The README's Python example runs as is, and its commands are what .ci/run runs."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def test_python_example_runs_as_is(capsys):
    (block,) = re.findall(r"## In Python\n\n```python\n(.*?)```", README, re.S)
    assert len(block.strip().splitlines()) <= 14
    exec(compile(block, "README.md", "exec"), {})
    out = capsys.readouterr().out.split()
    assert out[0] == "True"


def test_urdf_arm_example_runs_as_is(capsys):
    (block,) = re.findall(r"### Any URDF arm\n.*?```python\n(.*?)```", README, re.S)
    exec(compile(block, "README.md", "exec"), {})
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[:2] for line in lines] == [["ur5", "True"], ["panda", "True"]]


def test_ci_runs_the_readme_test_command():
    commands = re.findall(r"```bash\n# install and run the whole test suite.*?\n(.*?)\n```", README, re.S)
    assert len(commands) == 1
    assert commands[0] in (ROOT / ".ci" / "run").read_text()
    assert "ipoa demo" in README.split("## In Python")[0]
