"""Capsules in code and in capsule files: strict reading, every bad entry named."""

from __future__ import annotations

import json

import pytest

import ipoa

TOOL = {"name": "tool", "frame": "tool0", "a": [0, 0, 0], "b": [0, 0, 0.1], "radius": 0.02}


@pytest.mark.parametrize(
    "data, field",
    [
        ({"capsules": 5}, "caps.json:capsules"),
        ({"capsules": {"a": 1}}, "caps.json:capsules"),
        ({"capsules": [dict(TOOL, radius="0.03")]}, r"caps.json:capsules\[0\].radius"),
        ({"capsules": [dict(TOOL, radius=True)]}, r"caps.json:capsules\[0\].radius"),
        ({"capsules": [dict(TOOL, radius=None)]}, r"caps.json:capsules\[0\].radius"),
        ({"capsules": [dict(TOOL, radius=-0.01)]}, r"caps.json:capsules\[0\].radius"),
        ({"capsules": [dict(TOOL, a=[True, 0, 0])]}, r"caps.json:capsules\[0\].a"),
        ({"capsules": [dict(TOOL, name="")]}, r"caps.json:capsules\[0\].name"),
        ({"capsules": [dict(TOOL, colour="red")]}, r"caps.json:capsules\[0\].colour"),
        ({"capsules": [{"name": "tool", "frame": "tool0", "a": [0, 0, 0]}]}, r"caps.json:capsules\[0\].b"),
        ({"capsules": [TOOL, TOOL]}, r"caps.json:capsules\[1\].name"),
        ({"capsules": [TOOL], "tool": 1}, "caps.json:tool"),
    ],
)
def test_capsule_files_are_read_strictly(tmp_path, data, field):
    path = tmp_path / "caps.json"
    path.write_text(json.dumps(data))
    with pytest.raises(ipoa.InvalidInputError, match=f"^{field}: "):
        ipoa.load_capsules(path)


def test_a_good_capsule_file_and_one_with_a_key_given_twice(tmp_path):
    path = tmp_path / "caps.json"
    path.write_text(json.dumps({"capsules": [TOOL]}))
    (tool,) = ipoa.load_capsules(path)
    assert (tool.name, tool.frame, tool.radius, tool.b.tolist()) == ("tool", "tool0", 0.02, [0.0, 0.0, 0.1])
    path.write_text('{"capsules": [{"name": "tool", "name": "other", "frame": "tool0", "a": [0, 0, 0], "b": [0, 0, 1]}]}')
    with pytest.raises(ipoa.InvalidInputError, match=r"^capsule file: the key 'name' is given twice .*caps.json"):
        ipoa.load_capsules(path)


@pytest.mark.parametrize(
    "call, field",
    [
        (lambda arm: arm.add_capsules(5), "capsules"),
        (lambda arm: arm.add_capsules("abc"), "capsules"),
        (lambda arm: arm.add_capsules([{"name": "x"}]), r"capsules\[0\]"),
        (lambda arm: arm.add_capsules([ipoa.Capsule("tool", "tool0", [0, 0, 0], [0, 0, 0.1]), arm.capsules[0]]), r"capsules\[1\].name"),
        (lambda arm: ipoa.Capsule("t", "tool0", [0, 0, 0], [0, 0, 1], "x"), r"capsules\[t\].radius"),
        (lambda arm: ipoa.Capsule("t", "", [0, 0, 0], [0, 0, 1]), r"capsules\[t\].frame"),
        (lambda arm: arm.with_capsules([ipoa.Capsule("plate", "base_link", [0, 0, 0], [0.1, 0, 0], 0.05)]), "capsules"),
    ],
)
def test_capsules_in_code_are_checked(call, field):
    with pytest.raises(ipoa.InvalidInputError, match=f"^{field}: "):
        call(ipoa.load_arm("ur5"))


def test_an_arm_whose_capsules_never_move_is_refused():
    """Capsules on the base alone would let every link pass through obstacles."""
    arm = ipoa.load_arm("ur5")
    base = ipoa.Capsule("plate", "base_link", [0, 0, 0], [0.1, 0, 0], 0.05)
    with pytest.raises(ipoa.InvalidInputError, match=r"^capsules: none of them moves with a joint"):
        arm.with_capsules([base])
    assert arm.with_capsules([base, arm.capsules[-1]]).capsule_names == ("plate", arm.capsules[-1].name)
