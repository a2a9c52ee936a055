"""Compiled exact level of the fitness: the candidates whose capsules touch something, refined on
the link geometry and penalised again, in one numba call per generation (two where Coal
must measure an overlap).

:func:`ipoa.kernels.compiled.compute_generation` marks the candidates the exact level would
change (``touched``: a sample under the safety margin on a pair with an exact level, none
surely under it) and returns the clearances, travels and collision samples it computed them
from. For each touched candidate, :func:`compute_exact_terms` does what the fitness's numpy
glue does with them (``Fitness._with_exact_level``):

1. the elements ``ExactModel.refine(q, clearance, margin + 1e-9, deep=False, spread=2)``
   refines: every (sample, pair) element under the margin on a covered pair, and the
   elements of the same pair up to two samples before and after one;
2. their exact clearances, the signed distance of the link geometry (the nearest-part search
   of :mod:`ipoa.kernels.convex`, the same operations as ``compute_closest``) less the
   pair's margin, where it is above the capsules' (which bound it from below);
3. the penalty and the smallest clearance from them, as ``Fitness._penalty`` computes them,
   down to the order of the sums (numpy's pairwise summation, :func:`_numpy_sum`), so that the
   terms are the numpy path's to the bit.

Where the cores of a row overlap and no cheap exact depth is known (Coal's EPA must measure
it), the row is returned with its parts' placements and its candidate is left unfinished:
the caller asks Coal, the reference, for those distances and calls again for those
candidates with them (see :func:`compute_exact_terms`). Arrays in, arrays out: nothing here
knows an ipoa type.
"""

from __future__ import annotations

import math

import numpy as np

from .compiled import HAVE_NUMBA, _completed_estimate, _jit
from .convex import HULL, POINT, most_rows, nearest_part, place_frames

__all__ = ["compute_exact_terms", "is_cached", "warm_up"]

_PAIRWISE_BLOCK = 128  # numpy's PW_BLOCKSIZE: sums of up to this many terms are not split
_SPREAD = 2  # ExactModel.refine(spread=2): samples before and after a chosen element, refined too


@_jit(inline="always")
def _block_sum(values: np.ndarray, start: int, n: int) -> float:
    """``values[start:start + n]`` for ``n <= 128`` summed as numpy's ``pairwise_sum`` sums a
    block: one by one from -0 below eight terms, else eight running sums added in pairs,
    then the remainder one by one.
    """
    if n < 8:
        total = -0.0
        for i in range(start, start + n):
            total += values[i]
        return total
    r0, r1, r2, r3 = values[start], values[start + 1], values[start + 2], values[start + 3]
    r4, r5, r6, r7 = values[start + 4], values[start + 5], values[start + 6], values[start + 7]
    i = 8
    while i < n - n % 8:
        j = start + i
        r0 += values[j]
        r1 += values[j + 1]
        r2 += values[j + 2]
        r3 += values[j + 3]
        r4 += values[j + 4]
        r5 += values[j + 5]
        r6 += values[j + 6]
        r7 += values[j + 7]
        i += 8
    total = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    for j in range(start + i, start + n):
        total += values[j]
    return total


@_jit
def _pairwise_sum(values: np.ndarray, n: int) -> float:
    """``values[:n]`` summed in the order of numpy's pairwise summation (``pairwise_sum`` for
    float64): a run of more than 128 terms is the sum of its two halves, split at a multiple
    of eight, each summed so in turn, left first; shorter runs are :func:`_block_sum`. The
    recursion is walked with a stack (numba's cache does not load recursive functions).
    """
    if n <= _PAIRWISE_BLOCK:
        return _block_sum(values, 0, n)
    # Each open run: its start, length, how far it is (0 new, 1 left half summed, 2 both) and the left half's sum.
    start = np.empty(64, dtype=np.int64)
    length = np.empty(64, dtype=np.int64)
    stage = np.empty(64, dtype=np.int64)
    left = np.empty(64)
    start[0], length[0], stage[0] = 0, n, 0
    top = 1
    total = 0.0
    while top > 0:
        t = top - 1
        half = length[t] // 2
        half -= half % 8
        if length[t] <= _PAIRWISE_BLOCK or stage[t] == 2:
            if length[t] <= _PAIRWISE_BLOCK:
                value = _block_sum(values, start[t], length[t])
            else:
                value = left[t] + total  # total: the right half's sum, just finished
            top -= 1
            if top == 0:
                return value
            parent = top - 1
            if stage[parent] == 0:
                left[parent] = value
                stage[parent] = 1
            else:
                total = value
                stage[parent] = 2
            continue
        # Open the next half: the left one first, then the right one.
        first = start[t] if stage[t] == 0 else start[t] + half
        count = half if stage[t] == 0 else length[t] - half
        start[top], length[top], stage[top] = first, count, 0
        top += 1
    return total


@_jit(inline="always")
def _numpy_sum(values: np.ndarray, n: int) -> float:
    """``np.sum(values[:n])`` to the bit: numpy starts a float sum from its identity 0."""
    return 0.0 + _pairwise_sum(values, n)


@_jit(inline="always")
def _smallest(values: np.ndarray, n: int) -> float:
    """The smallest of ``values[:n]`` (inf for none), in four running minima (a minimum does
    not depend on the order; four chains run faster than one).
    """
    a0 = a1 = a2 = a3 = math.inf
    i = 0
    while i + 4 <= n:
        a0 = min(a0, values[i])
        a1 = min(a1, values[i + 1])
        a2 = min(a2, values[i + 2])
        a3 = min(a3, values[i + 3])
        i += 4
    for j in range(i, n):
        a0 = min(a0, values[j])
    return min(min(a0, a1), min(a2, a3))


@_jit
def _penalty(
    clear: np.ndarray,
    travel: np.ndarray,
    b: int,
    between: bool,
    safety_margin: float,
    collision_weight: float,
    collision_offset: float,
    terms: np.ndarray,
) -> tuple[float, float]:
    """``Fitness._penalty`` of one candidate: its collision penalty and smallest clearance
    [m], from its clearances ``clear (K, P)`` [m] and the travels ``travel[b] (K - 1, P)``
    [m] (used with ``between``), with numpy's operations in numpy's order; ``terms`` is
    scratch space for ``K P`` numbers.
    """
    K, P = clear.shape
    m = safety_margin
    flat = clear.reshape(K * P)
    for i in range(K * P):
        terms[i] = max(m - flat[i], 0.0)
    depth = _numpy_sum(terms, K * P)
    lowest = _smallest(flat, K * P)
    if not between:
        return collision_weight * depth + collision_offset * (1.0 if lowest < m else 0.0), lowest
    # The between-sample estimates e_k: the secant through the step and (K > 2) the secants
    # through the neighbouring samples extended into it, from a neighbour capped at its
    # threshold (Fitness._exact_below). The secants only raise the first, so an estimate
    # whose first is at or above both the margin and the smallest value so far adds 0 to
    # the depths and leaves the minimum: it is not completed (the same numbers).
    for k in range(K - 1):
        for p in range(P):
            e = 0.5 * (clear[k, p] + clear[k + 1, p] - travel[b, k, p])
            if e >= m and e >= lowest:
                terms[k * P + p] = 0.0
                continue
            e = _completed_estimate(clear, travel, b, k, p, m, e)
            terms[k * P + p] = max(m - e, 0.0)
            lowest = min(lowest, e)
    depth = depth + _numpy_sum(terms, (K - 1) * P)
    return collision_weight * depth + collision_offset * (1.0 if lowest < m else 0.0), lowest


@_jit(inline="always")
def _chosen(clear: np.ndarray, b: int, pair_covered: np.ndarray, below: float, chosen: np.ndarray) -> None:
    """The elements of candidate ``b`` that ``ExactModel.refine(deep=False, spread=2)``
    refines, into ``chosen (K, P)``: on a covered pair, under ``below`` [m] or within
    :data:`_SPREAD` samples of one that is (the candidate is one it refines at all:
    ``touched``).
    """
    K, P = chosen.shape
    for k in range(K):
        for p in range(P):
            chosen[k, p] = False
    for k in range(K):
        for p in range(P):
            if pair_covered[p] and clear[b, k, p] < below:
                for near in range(max(k - _SPREAD, 0), min(k + _SPREAD + 1, K)):
                    chosen[near, p] = True


@_jit
def compute_exact_terms(
    samples: np.ndarray,
    clear: np.ndarray,
    travel: np.ndarray,
    touched: np.ndarray,
    joint_variation: np.ndarray,
    path_length: np.ndarray,
    total: np.ndarray,
    penalty: np.ndarray,
    min_clearance: np.ndarray,
    coal: np.ndarray,
    path_weight: float,
    collision_weight: float,
    collision_offset: float,
    safety_margin: float,
    between: bool,
    pair_covered: np.ndarray,
    pair_margin: np.ndarray,
    fk_rotation: np.ndarray,
    fk_translation: np.ndarray,
    fk_prismatic: np.ndarray,
    slot_start: np.ndarray,
    slot_local: np.ndarray,
    point_slot: np.ndarray,
    part_capsule: np.ndarray,
    part_rotation: np.ndarray,
    part_translation: np.ndarray,
    part_centre: np.ndarray,
    part_radius: np.ndarray,
    kind: np.ndarray,
    size: np.ndarray,
    sweep: np.ndarray,
    vertex_start: np.ndarray,
    vertices: np.ndarray,
    neighbor_start: np.ndarray,
    neighbors: np.ndarray,
    plane_start: np.ndarray,
    planes: np.ndarray,
    obstacle_pose: np.ndarray,
    pair_kind: np.ndarray,
    pair_obstacle: np.ndarray,
    pair_centre: np.ndarray,
    pair_radius: np.ndarray,
    row_start: np.ndarray,
    row_a: np.ndarray,
    row_b: np.ndarray,
    floor_height: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int, np.ndarray, np.ndarray, np.ndarray]:
    """The fitness terms of the touched candidates with the exact level (see the module).

    Rows of the nearest-part search that need the reference (overlapping cores without a
    cheap exact depth) are numbered in the order this call meets them: the first
    ``len(coal)`` take their distance from ``coal``, the rest are returned, and their
    candidates are left unfinished. A second call on those candidates alone, with Coal's
    distances of the rows returned, meets the same rows in the same order and finishes
    them; the distance of an element is then the smallest of its rows', as
    ``ExactModel._closest_compiled`` takes it.

    Args:
        samples: Every candidate's collision samples ``(B, K, dof)`` [rad], and
            ``clear (B, K, P)`` [m], ``travel (B, K - 1, P)`` [m] their clearances and
            travels, ``touched (B,)`` the candidates to refine: what ``compute_generation``
            returns.
        joint_variation: The candidates' ``sum_j w_j J_j`` [rad] and ``path_length``
            ``L`` [m], ``(B,)``; ``total``, ``penalty``, ``min_clearance`` their terms so
            far (copied, not written).
        coal: Signed distances [m] of the first rows left to the reference (empty: none
            known yet).
        path_weight, collision_weight, collision_offset, safety_margin, between: The
            fitness's settings (``safety_margin`` [m]).
        pair_covered: Per pair, whether it has an exact level; ``pair_margin`` what is
            subtracted from its signed distance [m] (the scene's margin, 0 for self pairs).
        fk_rotation: The rest, from ``fk_rotation`` to ``floor_height``: the exact level's
            tables, as :func:`ipoa.kernels.convex.compute_closest` takes them.

    Returns:
        ``(total, penalty, min_clearance, left, elements, flag_row, flag_pose, flag_pair)``:
        the terms, the finished candidates' replaced; ``left (B,)`` the touched candidates
        with a row beyond ``coal`` (they keep their terms); how many (sample, pair) elements
        the finished candidates had; and those rows (numbered ``len(coal)`` on), their parts'
        placements (the first part's twelve numbers, then the second's, zeros for an
        obstacle or the floor) and their pairs.
    """
    B, K, P = clear.shape
    n_parts = len(part_capsule)
    C = len(point_slot) // 4
    total = total.copy()
    penalty = penalty.copy()
    min_clearance = min_clearance.copy()
    most = most_rows(row_start)
    pose = np.empty((n_parts + len(obstacle_pose), 12))
    for o in range(len(obstacle_pose)):
        for e in range(12):
            pose[n_parts + o, e] = obstacle_pose[o, e]
    # The arguments, grouped for the worker (compiled without reference counting).
    inputs = (samples, clear, travel, touched, joint_variation, path_length, coal)
    settings = (path_weight, collision_weight, collision_offset, safety_margin, between, pair_covered, pair_margin)
    chain = (fk_rotation, fk_translation, fk_prismatic, slot_start, slot_local, point_slot)
    parts = (part_capsule, part_rotation, part_translation, part_centre, part_radius)
    shapes = (kind, size, sweep, vertex_start, vertices, neighbor_start, neighbors, plane_start, planes)
    pair_tables = (pair_kind, pair_obstacle, pair_centre, pair_radius, row_start, row_a, row_b, floor_height)
    scratch = (
        np.empty((K, P), dtype=np.bool_),  # chosen
        np.empty((K, P)),  # refined
        np.empty(K * P),  # terms
        np.empty((slot_local.shape[0], 3)),  # slots
        np.empty((1, samples.shape[2])),  # sines
        np.empty((1, samples.shape[2])),  # cosines
        np.empty((C, 12)),  # frame
        pose,  # its obstacle rows set above (kept on a second call), its parts' rows by bound_rows
        np.empty((n_parts, 3)),  # centre
        np.empty(n_parts, dtype=np.int64),  # stamp: set to -1 by the worker on every call
        np.empty((4, 3)),  # W
        np.empty(most, dtype=np.int64),  # order
        np.empty(most),  # bounds
        np.empty(most, dtype=np.int64),  # element_row: one element's rows left to the reference
        np.empty((most, 24)),  # element_pose
    )
    room = 16  # the rows beyond coal the call can return; a call that meets more runs once more, with room for them
    while True:
        left = np.zeros(B, dtype=np.bool_)
        flag_row, flag_pose, flag_pair = np.empty(room, dtype=np.int64), np.empty((room, 24)), np.empty(room, dtype=np.int64)
        out = (total, penalty, min_clearance, left, flag_row, flag_pose, flag_pair)
        flagged, elements = _exact_candidates(inputs, settings, chain, parts, shapes, pair_tables, out, scratch)
        if flagged <= room:
            return total, penalty, min_clearance, left, elements, flag_row[:flagged], flag_pose[:flagged], flag_pair[:flagged]
        room = flagged


@_jit(nrt=False)
def _exact_candidates(
    inputs: tuple, settings: tuple, chain: tuple, parts: tuple, shapes: tuple, pair_tables: tuple, out: tuple, scratch: tuple
) -> tuple[int, int]:
    """:func:`compute_exact_terms`' loop over the touched candidates, compiled without
    reference counting (see ``compiled._jit``), the arguments grouped as it packs them:
    ``(flagged, elements)``: the count of rows beyond ``coal``, written into ``out``'s flag
    arrays as far as they have room, and the finished candidates' elements. With more rows
    than room the caller calls again, from the start, with room for them all (the finished
    candidates' terms are then written again, the same).
    """
    samples, clear, travel, touched, joint_variation, path_length, coal = inputs
    path_weight, collision_weight, collision_offset, safety_margin, between, pair_covered, pair_margin = settings
    fk_rotation, fk_translation, fk_prismatic, slot_start, slot_local, point_slot = chain
    total, penalty, min_clearance, left, flag_row, flag_pose, flag_pair = out
    chosen, refined, terms, slots, sines, cosines, frame, pose, centre, stamp, W, order, bounds, element_row, element_pose = scratch
    search = (pose, centre, stamp, W, order, bounds)
    B, K, P = clear.shape
    for n in range(len(stamp)):
        stamp[n] = -1
    met = 0  # rows left to the reference met so far
    flagged = 0  # of them, those beyond coal
    below = safety_margin + 1e-9
    configuration = -1
    elements = 0
    for b in range(B):
        if not touched[b]:
            continue
        _chosen(clear, b, pair_covered, below, chosen)
        q = samples[b]
        computed = 0
        for k in range(K):
            placed = False
            for p in range(P):
                refined[k, p] = clear[b, k, p]
                if not chosen[k, p]:
                    continue
                if not placed:  # the capsule frames of sample k, once for all its pairs
                    configuration += 1
                    place_frames(q, k, fk_rotation, fk_translation, fk_prismatic, slot_start, slot_local, point_slot, slots, sines, cosines, frame)
                    placed = True
                best, _, referred = nearest_part(p, configuration, frame, parts, shapes, pair_tables, search, element_row, element_pose, 0)
                for f in range(referred):
                    if met < len(coal):
                        best = min(best, coal[met])
                    else:
                        if flagged < len(flag_row):  # beyond the room: counted, for the call again
                            flag_row[flagged] = element_row[f]
                            for e in range(24):
                                flag_pose[flagged, e] = element_pose[f, e]
                            flag_pair[flagged] = p
                        flagged += 1
                        left[b] = True
                    met += 1
                # ExactModel._fill: the exact clearance where it is above the capsules' bound.
                refined[k, p] = max(refined[k, p], best - pair_margin[p])
                computed += 1
        if left[b]:
            continue
        elements += computed
        penalty[b], min_clearance[b] = _penalty(refined, travel, b, between, safety_margin, collision_weight, collision_offset, terms)
        total[b] = joint_variation[b] + path_weight * path_length[b] + penalty[b]
    return flagged, elements


def is_cached() -> bool:
    """Whether numba's cache holds :func:`compute_exact_terms` for this source (False
    without numba, or when it is compiled in memory).
    """
    if not HAVE_NUMBA:
        return False
    try:
        return bool(compute_exact_terms._cache._cache_file._load_index())
    except AttributeError:  # no cache (compiled in memory), or numba's internals moved
        return False


def warm_up() -> float:
    """Compile (or load from numba's cache) :func:`compute_exact_terms` on a tiny problem: a
    one-joint arm whose one part, a tetrahedron, is refined against a sphere at three
    samples; the time it took [s] (0 without numba).
    """
    import time

    if not HAVE_NUMBA:
        return 0.0
    started = time.perf_counter()
    i64 = np.int64
    B, K, P = 1, 3, 1
    compute_exact_terms(
        np.zeros((B, K, 1)),
        np.full((B, K, P), -0.01),
        np.zeros((B, K - 1, P)),
        np.ones(B, dtype=np.bool_),
        np.zeros(B),
        np.zeros(B),
        np.zeros(B),
        np.zeros(B),
        np.zeros(B),
        np.zeros(0),
        1.0,
        100.0,
        10.0,
        0.0,
        True,
        np.ones(P, dtype=np.bool_),
        np.zeros(P),
        np.zeros((1, 3, 3)),
        np.zeros((1, 3)),
        np.zeros(1, dtype=np.bool_),
        np.array([0, 4, 4], dtype=i64),
        np.eye(4, 3),
        np.arange(4, dtype=i64),
        np.zeros(1, dtype=i64),
        np.eye(3)[None].copy(),
        np.zeros((1, 3)),
        np.zeros((1, 3)),
        np.ones(1),
        np.array([HULL, POINT], dtype=i64),
        np.zeros((2, 3)),
        np.array([0.0, 0.1]),
        np.array([0, 4, 4], dtype=i64),
        np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),
        np.array([0, 3, 6, 9, 12], dtype=i64),
        np.array([1, 2, 3, 0, 2, 3, 0, 1, 3, 0, 1, 2], dtype=i64),
        np.array([0, 0, 0], dtype=i64),
        np.zeros((0, 4)),
        np.array([[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 2.0, 0.0, 0.0]]),
        np.zeros(P, dtype=i64),
        np.zeros(P, dtype=i64),
        np.zeros((P, 3)),
        np.ones(P),
        np.array([0, 1], dtype=i64),
        np.zeros(1, dtype=i64),
        np.full(1, -1, dtype=i64),
        0.0,
    )
    return time.perf_counter() - started
