"""A collision-free joint-space path by RRT-Connect, as start points for the optimiser.

Some problems are narrow passages for IPOA: a grasp inside a cage, reached between two bars.
The optimiser's start points (the straight line and random free configurations,
:func:`~ipoa.planning.planner.free_starts`) then rarely lie on the far side of the opening,
and the search does not find the way. A sampling-based planner does: RRT-Connect (J. J.
Kuffner and S. M. LaValle, "RRT-Connect: An efficient approach to single-query path
planning", ICRA 2000) grows a tree from the start and one from the goal and joins them.

:func:`find_path` runs it with the problem's own collision model (capsules, and the exact
level where the problem has one) checked at samples :data:`CHECK_STEP` apart along every
edge, then takes out corners: string pulling from both ends (on to the farthest vertex in
clear line of sight), then random shortcuts. Its corners become the intermediate points
of a start point of the optimiser (:func:`path_starts`), which smooths the polyline into
quintic legs; the plan is certified like any other. The path is a heuristic: its edges are
checked at samples only, which is what the certificate is for.

Every edge and every connection is checked as one batch of capsule clearances (one call for
all its samples), and with the exact level only up to its first blocked sample; randomness
comes from the generator passed in.
"""

from __future__ import annotations

import numpy as np

from ..optimizers.base import Deadline
from .fitness import compute_configuration_clearances
from .problem import Problem

__all__ = ["CHECK_STEP", "EXTEND_STEP", "MAX_NODES", "find_path", "path_starts"]

CHECK_STEP = 0.05
"""Largest joint change [rad] between the samples at which an edge is checked."""
EXTEND_STEP = 0.4
"""Longest edge [rad, Euclidean in joint space] a tree grows by towards a random sample."""
MAX_NODES = 4000
"""Nodes both trees may hold together before the search gives up."""
_SHORTCUTS = 60  # random shortcut attempts on a found path


_EXACT_CHUNK = 4  # configurations _first_blocked hands to the exact level at a time


def _first_blocked(problem: Problem, q: np.ndarray) -> int:
    """The index of the first configuration of ``q (M, dof)`` that is not clear, or ``M``.

    Clear means every pair's clearance is above 0: the capsules', refined by the exact level
    where they are under 0 (``ExactModel.refine``). The capsules of all of ``q`` come in one
    call; the exact level, which is the costly part (Coal's depth of overlapping link
    geometry), is computed only for the configurations whose capsules are not clear, a few
    at a time in order, and only until one is found blocked: an edge is cut there, whatever
    lies beyond. Each element's exact value is its own, so the answer is the one from
    refining all of ``q``.
    """
    clearance = compute_configuration_clearances(problem, q)
    if not clearance.shape[1]:
        return len(q)
    lowest = np.ascontiguousarray(clearance.T).min(axis=0)
    exact = problem.exact_model
    doubtful = np.flatnonzero(lowest <= 0)
    if exact is None:
        return int(doubtful[0]) if len(doubtful) else len(q)
    for start in range(0, len(doubtful), _EXACT_CHUNK):
        rows = doubtful[start : start + _EXACT_CHUNK]
        refined = exact.refine(q[rows], clearance[rows], 0.0)
        blocked = np.flatnonzero(np.ascontiguousarray(refined.T).min(axis=0) <= 0)
        if len(blocked):
            return int(rows[blocked[0]])
    return len(q)


def _free_prefix(problem: Problem, a: np.ndarray, b: np.ndarray) -> float:
    """The largest fraction ``s`` such that the segment from ``a`` to ``a + s (b - a)`` is clear
    at its samples (1: all of it; 0: not even the first sample after ``a``).
    """
    count = max(1, int(np.ceil(float(np.abs(b - a).max()) / CHECK_STEP)))
    fractions = np.arange(1, count + 1) / count
    first = _first_blocked(problem, a + fractions[:, None] * (b - a))
    return 1.0 if first == count else (float(fractions[first - 1]) if first > 0 else 0.0)


class _Tree:
    """Nodes (configurations) and their parents, in growing arrays."""

    def __init__(self, root: np.ndarray) -> None:
        self.nodes = np.empty((256, len(root)))
        self.nodes[0] = root
        self.parents = [-1]

    def __len__(self) -> int:
        return len(self.parents)

    def nearest(self, q: np.ndarray) -> int:
        d = self.nodes[: len(self)] - q
        return int(np.argmin(np.einsum("ij,ij->i", d, d)))

    def add(self, q: np.ndarray, parent: int) -> int:
        if len(self) == len(self.nodes):
            self.nodes = np.concatenate([self.nodes, np.empty_like(self.nodes)])
        self.nodes[len(self)] = q
        self.parents.append(parent)
        return len(self) - 1

    def branch(self, index: int) -> list[np.ndarray]:
        """The configurations from the root to node ``index``."""
        out = []
        while index >= 0:
            out.append(self.nodes[index].copy())
            index = self.parents[index]
        return out[::-1]


def _steer(a: np.ndarray, b: np.ndarray, step: float) -> np.ndarray:
    d = b - a
    length = float(np.linalg.norm(d))
    return b if length <= step else a + d * (step / length)


def find_path(
    problem: Problem, rng: np.random.Generator, box: tuple[np.ndarray, np.ndarray], deadline: Deadline | None = None, max_nodes: int = MAX_NODES
) -> np.ndarray | None:
    """A path from the start to the goal whose edges are clear at their samples, shortcut,
    shape ``(k, dof)`` [rad] with the start first and the goal last; None when the trees do
    not meet within ``max_nodes`` nodes (or before ``deadline``).

    Random samples are drawn uniformly in ``box`` (lower, upper [rad]; the search box of the
    plan), the inactive joints (:attr:`ipoa.Arm.active_joints`: they move no capsule) at the
    start's values; the planner keeps them on the straight line whatever the path says.
    """
    arm = problem.arm
    active = arm.active_joints
    lower, upper = (np.where(active, bound, problem.start) for bound in box)
    trees = (_Tree(problem.start), _Tree(problem.goal))
    a, b = trees
    while len(a) + len(b) < max_nodes:
        if deadline is not None and deadline.expired():
            return None
        target = rng.uniform(lower, upper)
        near = a.nearest(target)
        step = _steer(a.nodes[near], target, EXTEND_STEP)
        s = _free_prefix(problem, a.nodes[near], step)
        if s > 0:
            new = a.add(a.nodes[near] + s * (step - a.nodes[near]), near)
            # Connect: the other tree runs straight at the new node, as far as it is clear.
            other = b.nearest(a.nodes[new])
            s = _free_prefix(problem, b.nodes[other], a.nodes[new])
            if s == 1.0:
                path = a.branch(new) + b.branch(other)[::-1]
                if a is trees[1]:
                    path = path[::-1]
                return _shortcut(problem, np.array(path), rng)
            if s > 0:
                b.add(b.nodes[other] + s * (a.nodes[new] - b.nodes[other]), other)
        a, b = b, a
    return None


def _shortcut(problem: Problem, path: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """``path`` with fewer corners: from each kept vertex, straight on to the farthest later
    vertex in clear line of sight (string pulling, from both ends), then random pairs of
    vertices joined straight where that is clear.
    """
    for _ in range(2):
        kept = [path[0]]
        i = 0
        while i < len(path) - 1:
            j = next(j for j in range(len(path) - 1, i, -1) if j == i + 1 or _free_prefix(problem, path[i], path[j]) == 1.0)
            kept.append(path[j])
            i = j
        path = np.array(kept[::-1])  # the second round pulls from the other end
    path = list(path)
    for _ in range(_SHORTCUTS):
        if len(path) <= 2:
            break
        i, j = sorted(rng.choice(len(path), 2, replace=False).tolist())
        if j - i >= 2 and _free_prefix(problem, path[i], path[j]) == 1.0:
            path = path[: i + 1] + path[j:]
    return np.array(path)


def path_starts(problem: Problem, path: np.ndarray, n: int) -> np.ndarray:
    """``n`` intermediate points on the polyline ``path`` (start to goal), shape ``(n, dof)``
    [rad]: its corners when it has ``n``; fewer corners are joined by points evenly spaced on
    its longest pieces; more are thinned evenly.
    """
    knots = list(path)
    corners = len(knots) - 2
    if corners > n:
        keep = np.round(np.linspace(1, corners, n)).astype(int)
        knots = [knots[0], *(knots[k] for k in keep), knots[-1]]
    while len(knots) - 2 < n:
        lengths = [float(np.linalg.norm(q1 - q0)) for q0, q1 in zip(knots[:-1], knots[1:])]
        k = int(np.argmax(lengths))
        knots.insert(k + 1, 0.5 * (knots[k] + knots[k + 1]))
    return np.array(knots[1:-1])
