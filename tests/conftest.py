"""Shared fixtures: the paper's arm and the example scenes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import ipoa

SCENES = Path(__file__).parent / "scenes"


@pytest.fixture(scope="session")
def arm() -> ipoa.Arm:
    """The paper's arm, ipoa6."""
    return ipoa.load_arm("ipoa6")


@pytest.fixture(scope="session")
def one_obstacle(arm: ipoa.Arm) -> ipoa.Problem:
    """The demo scene: one sphere across the direct move."""
    return ipoa.load_scene(Path(ipoa.__file__).parent / "scenes" / "paper-one.json").to_problem()


@pytest.fixture()
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)
