"""The stepping solver's compiled kernels (numba): the steps of w_c over a run of frames.

stepping.py's :class:`~.stepping.Stepping` owns the state and calls :func:`frames` once for
the output steps it advances over (a call's arguments cost some 30 us: not one a frame); its
module doc gives the scheme. A frame's steps take w_A between the two elastic samples by
cubic Hermite interpolation (:func:`hermite`), solve the average-acceleration Newmark step
of w_c (:func:`newmark`, BETA = 1/4, GAMMA = 1/2) and check the track's nodes against the
bounds of their branches. A step whose end leaves a branch is settled as the superposition
solver settles its steps (zone_kernels.settle): switched from the step's starting state
(law._switch), the changed rows of the factor updated (banded.refactor) and the step
solved again, until its branches reproduce themselves; a step solved again solves the
change only, on the rows near the changed ones (:func:`_resolve`). A step reads w_c's
state from one buffer and writes the next into another, so that the starting state it may
be solved again from is kept without a copy; the scratch arrays are a passage's
(:class:`Workspace`).
"""
from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from ..linear import banded
from ..model import law
from .zone_kernels import hermite_peak


class Correction(NamedTuple):
    """w_c's state on the extended grid, (N,) each: displacement, velocity, acceleration."""

    w: np.ndarray
    v: np.ndarray
    a: np.ndarray


class StepMatrix(NamedTuple):
    """The step's matrix on the extended grid and what it is made of.

    ``diagonal`` (N,) = D4's diagonal + k + 2 c / h + 4 rho / h^2 with ``factor`` its
    banded factor (banded.factor); ``d4`` (BAND + 1,) the stencil over dx^4;
    ``k_A``, ``c_A`` (N,) branch A's stiffness and damping (the sponge included); the track's
    nodes start at index ``start``; ``reach`` the rows past a change over which the step's
    response to it falls below ``SMALL`` of itself (:func:`reach`).
    """

    diagonal: np.ndarray
    factor: np.ndarray
    d4: np.ndarray
    k_A: np.ndarray
    c_A: np.ndarray
    start: int
    reach: int


class Branches(NamedTuple):
    """The track's nodes on their branches, (M,) each.

    (k_A - k, c_A - c, R_h) the forcing's coefficients and (lower, upper) the bounds of the
    branch (zone_kernels.coefficients), for the foundation state (``branch``, ``u_m``,
    ``R_m``) they were taken from.
    """

    dk: np.ndarray
    dc: np.ndarray
    R_h: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    branch: np.ndarray
    u_m: np.ndarray
    R_m: np.ndarray


class Workspace(NamedTuple):
    """Scratch arrays of a frame's steps, made once a passage (M nodes, N rows of the grid).

    (w_A0, v_A0), (w_A, v_A): w_A at a step's start and end; (u0, ud0), (u1, ud1): the
    settlement; ``spare``: the :class:`Correction` a step writes into. For :func:`_settle`:
    the nodes it switches (``touched``, ``seen``: all False between calls, ``nodes``), their
    starting state and bounds, their coefficients before a try (``old_*``), for a re-solve
    of a few rows ``rhs`` (N,), by row, and for a try the nodes off their bounds
    (``crossing``) and the state of those it switches, gathered for law._switch
    (``picked_branch``, ``picked`` (9, M): u_m, R_m, u, u_dot, k_A..k_D, the peak).
    """

    w_A0: np.ndarray
    v_A0: np.ndarray
    w_A: np.ndarray
    v_A: np.ndarray
    u0: np.ndarray
    ud0: np.ndarray
    u1: np.ndarray
    ud1: np.ndarray
    spare: Correction
    touched: np.ndarray
    seen: np.ndarray
    nodes: np.ndarray
    start_branch: np.ndarray
    start_u_m: np.ndarray
    start_R_m: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    old_dk: np.ndarray
    old_dc: np.ndarray
    old_R_h: np.ndarray
    rhs: np.ndarray
    crossing: np.ndarray
    picked_branch: np.ndarray
    picked: np.ndarray


def workspace(M: int, N: int, branch_dtype) -> Workspace:
    """Return a :class:`Workspace` for M track nodes on a grid of N rows."""
    def empty(dtype=float):
        return np.empty(M, dtype=dtype)
    return Workspace(*(empty() for _ in range(8)),
                     Correction(np.empty(N), np.empty(N), np.empty(N)),
                     empty(np.int64), np.zeros(M, dtype=np.bool_), empty(np.int64),
                     empty(branch_dtype), *(empty() for _ in range(7)), np.empty(N),
                     np.zeros(M, dtype=np.bool_), empty(branch_dtype), np.empty((9, M)))


@numba.njit(cache=True, nogil=True)
def step_diagonal(d4, k_A, c_A, dk, dc, rho, h):  # pragma: no cover (compiled)
    """Return the step matrix's diagonal: D4's + k + 2 c / h + 4 rho / h^2.

    k = k_A - dk and c = c_A - dc; scalars or arrays alike (the nodes' entries).
    """
    return d4 + k_A - dk + 2.0 / h * (c_A - dc) + 4.0 * rho / h ** 2


@numba.njit(cache=True, nogil=True)
def hermite(w0, v0, w1, v1, dt, th, w_A, v_A):  # pragma: no cover (compiled)
    """Write (w_A, w_A_t) at the fraction th of a sample step dt into ``w_A``, ``v_A``.

    The cubic Hermite interpolant of (w, w_t) at the step's two ends, and its derivative.
    """
    h00, h10 = 2 * th ** 3 - 3 * th ** 2 + 1, th ** 3 - 2 * th ** 2 + th
    h01, h11 = -2 * th ** 3 + 3 * th ** 2, th ** 3 - th ** 2
    d00, d10 = 6 * th ** 2 - 6 * th, 3 * th ** 2 - 4 * th + 1
    d11 = 3 * th ** 2 - 2 * th
    for j in range(w0.size):
        w_A[j] = h00 * w0[j] + h10 * dt * v0[j] + h01 * w1[j] + h11 * dt * v1[j]
        v_A[j] = d00 * (w0[j] - w1[j]) / dt + d10 * v0[j] + d11 * v1[j]


@numba.njit(cache=True, nogil=True)
def newmark(state, out, matrix, branches, w_A, v_A, rho, h, u,
            u_dot):  # pragma: no cover (compiled)
    """Write w_c's state one step h after ``state`` into ``out`` (:class:`Correction` each).

    ``matrix`` is the :class:`StepMatrix` for this h, ``branches`` the :class:`Branches`;
    w_A, v_A (M,) at the step's end. The forcing at the track's nodes is
    dk w_A + dc v_A + R_h (stepping.py's module doc). Writes the track's settlement at the
    step's end and its rate into ``u``, ``u_dot`` (M,) (:func:`_settlement`).
    """
    w, v, a = state
    x = out.w                               # the right-hand side, then the solution
    n, M = w.size, w_A.size
    b1, b2 = 4.0 / h ** 2, 4.0 / h          # 1 / (BETA h^2), 1 / (BETA h)
    g1 = 2.0 / h                            # GAMMA / (BETA h); GAMMA / BETA - 1 = 1
    c_A, start = matrix.c_A, matrix.start
    dk, dc, R_h = branches.dk, branches.dc, branches.R_h
    for i in range(n):                      # two loops of few arrays each: both vectorise
        x[i] = rho * (b1 * w[i] + b2 * v[i] + a[i]) + c_A[i] * (g1 * w[i] + v[i])
    x_t, w_t, v_t = x[start:start + M], w[start:start + M], v[start:start + M]
    for j in range(M):
        x_t[j] += dk[j] * w_A[j] + dc[j] * (v_A[j] - g1 * w_t[j] - v_t[j]) + R_h[j]
    banded.solve_into(matrix.factor, matrix.d4, x, x)
    v_out, a_out = out.v, out.a
    for i in range(n):
        a_new = b1 * (x[i] - w[i]) - b2 * v[i] - a[i]
        v_out[i] = v[i] + 0.5 * h * (a[i] + a_new)
        a_out[i] = a_new
    _settlement(out, start, w_A, v_A, u, u_dot)


@numba.njit(cache=True, nogil=True)
def _take(matrix, branches, zone, nodes, scale, rho, h):  # pragma: no cover (compiled)
    """Take the zone's branches at ``nodes`` into ``branches`` and the matrix.

    Returns whether they changed. Only the nodes whose foundation state differs from the
    one ``branches`` holds are taken again; rows whose stiffness or damping changed are
    refactored (banded.refactor). A change of R_h alone within ``scale`` (a peak settling)
    is no change.
    """
    first, last, changed = -1, -1, False
    for j in nodes:
        b = zone.branch[j]
        if b == branches.branch[j] and zone.u_m[j] == branches.u_m[j] and \
                zone.R_m[j] == branches.R_m[j]:
            continue
        k, R_h, branches.lower[j], branches.upper[j] = law._branch(
            b, zone.u_m[j], zone.R_m[j], zone.k_A[j], zone.k_B[j], zone.k_C[j], zone.k_D[j],
            zone.u_el, zone.switch_ratio)
        dk = zone.k_elastic[j] - k
        dc = zone.c_elastic[j] - (zone.c_S if b == law.S else zone.c[j])
        if dk != branches.dk[j] or dc != branches.dc[j]:
            i = matrix.start + j
            matrix.diagonal[i] = step_diagonal(matrix.d4[0], matrix.k_A[i], matrix.c_A[i], dk,
                                               dc, rho, h)
            first = i if first < 0 else min(first, i)
            last = max(last, i)
            changed = True
        elif abs(R_h - branches.R_h[j]) > scale:
            changed = True
        branches.dk[j], branches.dc[j], branches.R_h[j] = dk, dc, R_h
        branches.branch[j], branches.u_m[j], branches.R_m[j] = b, zone.u_m[j], zone.R_m[j]
    if first >= 0:
        banded.refactor(matrix.diagonal, matrix.d4, matrix.factor, first, last)
    return changed


@numba.njit(cache=True, nogil=True)
def _settlement(state, start, w_A, v_A, u, u_dot):  # pragma: no cover (compiled)
    """Write the track's settlement u = -(w_A + w_c) and its rate into ``u``, ``u_dot``."""
    for j in range(u.size):
        u[j] = -(w_A[j] + state.w[start + j])
        u_dot[j] = -(v_A[j] + state.v[start + j])


@numba.njit(cache=True, nogil=True)
def _leaves(u, u_dot, branches):  # pragma: no cover (compiled)
    """Whether any node's settlement u, rate u_dot (M,) leaves the bounds of its branch.

    _settle's test of a crossing, for all nodes at once: without a branch in the loop, it
    vectorises.
    """
    lower, upper, branch = branches.lower, branches.upper, branches.branch
    crossed = 0
    for j in range(u.size):
        on_B_down = (branch[j] == law.B) & (u_dot[j] < 0.0)
        crossed += (u[j] > upper[j]) | (u[j] < lower[j]) | on_B_down
    return crossed > 0


SMALL = 1e-16               # at its ends the change is below this share of its largest
MARGIN = 1.1                # a re-solve's first rows over those the decay rate asks


def reach(diagonal, d4) -> int:
    """Return the rows past a change a re-solve of a few rows starts with (:func:`_resolve`).

    The step's matrix is the stencil ``d4`` (BAND + 1,) plus a diagonal m >= m_min (the
    foundation, damping and mass terms). Its Green's function falls from row to row as the
    slowest-decaying root z (|z| < 1) of the stencil's characteristic polynomial with
    m_min on the diagonal: to ``SMALL`` of itself over ln(1 / SMALL) / -ln|z| rows, and
    ``MARGIN`` times that. It grows as the step does (about as h^(-1/2)): a re-solve
    that started from a fixed reach was solved twice at large steps.
    """
    m_min = float(np.min(diagonal - d4[0]))
    stencil = np.r_[d4[:0:-1], d4[0] + m_min, d4[1:]]
    z = np.abs(np.roots(stencil))
    slowest = float(z[z < 1.0].max())
    return int(np.ceil(MARGIN * np.log(1.0 / SMALL) / -np.log(slowest)))


@numba.njit(cache=True, nogil=True)
def _resolve(saved, state, matrix, branches, work, n_touched, w_A, v_A, rho, h, reach,
             small):  # pragma: no cover (compiled)
    """Solve the step again after some nodes changed their coefficients; return True.

    ``state`` holds the step solved from ``saved`` on the coefficients ``work.old_*`` had
    at the touched nodes; ``branches`` and the matrix hold the new ones. The change of the
    solution solves the new matrix against a right-hand side non-zero at the changed rows
    only, and decays away from them at the rate of the step's Green's function (the
    factor's 30 rows to round-off, banded.refactor): it is solved on the rows within
    ``reach`` of them alone, twice as far while it has not fallen below ``small`` of itself
    at the ends, and on the whole grid once that is over half of it (returns False: nothing
    done). The new state and (u1, ud1) follow in those rows. They are solved with the
    twisted factor, already updated for the new coefficients, and no factorisation of
    their own (which took some 75 cycles a row): rows within one half by its two
    substitutions (banded.solve_near), rows about the middle ones by both halves' from
    their ends to the middle and back (banded.solve_across, widened to the middle rows).
    """
    n, start = state.w.size, matrix.start
    top, bottom = matrix.factor.top, matrix.factor.bottom
    m, nB = top.shape[1] - banded.BAND, bottom.shape[1] - banded.BAND
    g1, b1, b2 = 2.0 / h, 4.0 / h ** 2, 4.0 / h
    lo, hi = n, -1
    for a in range(n_touched):
        j = work.touched[a]
        if (branches.dk[j] != work.old_dk[j] or branches.dc[j] != work.old_dc[j]
                or branches.R_h[j] != work.old_R_h[j]):
            lo, hi = min(lo, start + j), max(hi, start + j)
    if hi < 0:
        return True
    while True:
        first, last = max(0, lo - reach), min(n - 1, hi + reach)
        if 2 * (last + 1 - first) > n:
            return False
        across = last >= m and first < n - nB
        if across:                          # with the middle and both halves' last rows
            first, last = min(first, m - banded.BAND), max(last, n - nB + banded.BAND - 1)
        r = work.rhs[first:last + 1]
        r[:] = 0.0
        for a in range(n_touched):
            j = work.touched[a]
            i = start + j
            if i < lo or i > hi:                # unchanged
                continue
            d_k, d_c = branches.dk[j] - work.old_dk[j], branches.dc[j] - work.old_dc[j]
            r[i - first] = (d_k * w_A[j] + d_c * v_A[j] + branches.R_h[j] - work.old_R_h[j]
                            - d_c * (g1 * saved.w[i] + saved.v[i])
                            + (d_k + g1 * d_c) * state.w[i])
        if across:
            banded.solve_across(matrix.factor, matrix.d4, work.rhs, first, last)
        elif last < m:                      # the top half's rows
            banded.solve_near(top, r, first)
        else:                               # the bottom half's, in its order
            banded.solve_near(bottom, r[::-1], n - 1 - last)
        big = 0.0
        for q in range(r.size):
            big = max(big, abs(r[q]))
        ends = 0.0
        if first > 0:
            ends = max(ends, np.abs(r[:banded.BAND]).max())
        if last < n - 1:
            ends = max(ends, np.abs(r[-banded.BAND:]).max())
        if ends <= small * big:
            break
        reach *= 2
    w, v, a_ = saved.w[first:last + 1], saved.v[first:last + 1], saved.a[first:last + 1]
    w_new, v_new, a_new = state.w[first:last + 1], state.v[first:last + 1], \
        state.a[first:last + 1]
    for q in range(r.size):                     # of few arrays each: they vectorise
        w_new[q] += r[q]
    for q in range(r.size):
        acc = b1 * (w_new[q] - w[q]) - b2 * v[q] - a_[q]
        v_new[q] = v[q] + 0.5 * h * (a_[q] + acc)
        a_new[q] = acc
    # the track's rows among them (some: the changed rows are the track's)
    lo, hi = max(first, start), min(last + 1, start + w_A.size)
    _settlement(Correction(state.w[lo:hi], state.v[lo:hi], state.a[lo:hi]), 0,
                w_A[lo - start:hi - start], v_A[lo - start:hi - start],
                work.u1[lo - start:hi - start], work.ud1[lo - start:hi - start])
    return True


@numba.njit(cache=True, nogil=True)
def _settle(saved, state, solved, matrix, branches, zone, work, w_A, v_A, scale, rho, h,
            tries, changes):  # pragma: no cover (compiled)
    """Settle a step whose end (u1, ud1) leaves its branches; return (moved, changes).

    Each try switches the nodes that cross the bounds of the step's starting branches
    (law._switch on them alone: the others keep their branch), from the starting state
    (``saved``, the zone as it is on entry), a peak on B located on the Hermite cubic of
    (u0, ud0) and (u1, ud1) (``work``'s; w_A, v_A at the step's end), and solves the step
    from ``saved`` into ``state`` again on the branches it led to, until they reproduce
    themselves (at most ``tries`` solves; with none, the nodes switch at the step's end and
    the step stands as solved, or at rest where w_c was at rest and not solved).
    ``solved``: ``state`` holds the step solved from ``saved``, so that a new solve is
    that of its change (:func:`_resolve`). Writes the changes (node, from, to) into
    ``changes``; ``state`` ends solved on the branches it ends on. ``moved``: the step was
    solved again (the branches' coefficients changed). Only the nodes a try switches are
    touched: their starting state is kept, and each try puts them back to it first.
    """
    M = work.u1.size
    u0, ud0, u1, ud1 = work.u0, work.ud0, work.u1, work.ud1
    touched, seen, lower, upper = work.touched, work.seen, work.lower, work.upper
    n_touched, count, moved = 0, 0, False
    for attempt in range(max(tries, 1)):
        for a in range(n_touched):
            j = touched[a]
            zone.branch[j], zone.u_m[j], zone.R_m[j] = work.start_branch[j], \
                work.start_u_m[j], work.start_R_m[j]
        crossing, branch = work.crossing, zone.branch
        b_lower, b_upper = branches.lower, branches.upper
        for j in range(M):                  # without a branch in the loop, it vectorises
            crossing[j] = ((u1[j] > b_upper[j]) | (u1[j] < b_lower[j])
                           | ((branch[j] == law.B) & (ud1[j] < 0.0)))
        for a in range(n_touched):          # the touched nodes against their starting bounds
            j = touched[a]
            crossing[j] = ((u1[j] > upper[j]) | (u1[j] < lower[j])
                           | ((branch[j] == law.B) & (ud1[j] < 0.0)))
        n = 0
        for j in range(M):
            if not crossing[j]:
                continue
            work.nodes[n] = j
            n += 1
            if not seen[j]:
                seen[j] = True
                touched[n_touched] = j
                n_touched += 1
                work.start_branch[j], work.start_u_m[j], work.start_R_m[j] = \
                    zone.branch[j], zone.u_m[j], zone.R_m[j]
                lower[j], upper[j] = branches.lower[j], branches.upper[j]
        nodes = work.nodes[:n]
        count = 0
        if n:
            b, g = work.picked_branch[:n], work.picked[:, :n]   # the nodes' own, gathered
            for a in range(n):
                j = nodes[a]
                b[a], g[0, a], g[1, a], g[2, a], g[3, a] = zone.branch[j], zone.u_m[j], \
                    zone.R_m[j], u1[j], ud1[j]
                g[4, a], g[5, a], g[6, a], g[7, a] = zone.k_A[j], zone.k_B[j], zone.k_C[j], \
                    zone.k_D[j]
                g[8, a] = u1[j]                 # the peak, located if it is inside the step
                if zone.branch[j] == law.B and ud1[j] < 0.0 and ud0[j] >= 0.0:
                    g[8, a] = hermite_peak(u0[j], u1[j], ud0[j], ud1[j], h)
            count = law._switch(b, g[0], g[1], g[4], g[5], g[6], g[7], zone.u_el,
                                zone.switch_ratio, g[2], g[3], g[8], changes)
            for a in range(n):
                j = nodes[a]
                zone.branch[j], zone.u_m[j], zone.R_m[j] = b[a], g[0, a], g[1, a]
            for r in range(count):
                changes[r, 0] = nodes[changes[r, 0]]
        for a in range(n_touched):
            j = touched[a]
            work.old_dk[j], work.old_dc[j], work.old_R_h[j] = branches.dk[j], \
                branches.dc[j], branches.R_h[j]
        if not _take(matrix, branches, zone, touched[:n_touched], scale, rho, h):
            break
        moved = True
        if attempt == tries:
            if not solved:                  # w_c at rest, not stepped: it stands at rest
                state.w[:] = saved.w
                state.v[:] = saved.v
                state.a[:] = saved.a
            break
        if not (solved and _resolve(saved, state, matrix, branches, work, n_touched, w_A,
                                    v_A, rho, h, matrix.reach, SMALL)):
            newmark(saved, state, matrix, branches, w_A, v_A, rho, h, u1, ud1)
        solved = True
    for a in range(n_touched):
        seen[touched[a]] = False
    return moved, count


@numba.njit(cache=True, nogil=True)
def frames(w, v, dt, substeps, rho, scale, active, plastic, tries, state, matrix, branches,
           zone, work, changes, events, edge, w_c, v_c):  # pragma: no cover (compiled)
    """Step w_c over the frames between the elastic samples ``w``, ``v`` (F + 1, M), in place.

    Frame f goes from sample f to f + 1 (:func:`frame`, the arguments as there); after it
    w_c and its rate at the track's nodes are written into ``w_c[f]``, ``v_c[f]`` (F, M).
    A step with branch changes is an event: ``events[e]`` = (frame, step, first row, count)
    of its rows (node, from, to) in ``changes``. The frames stop early after one whose
    foundation has left branch A within ``edge`` nodes of an end, or when ``changes`` or
    ``events`` could not hold another frame's. Returns (active, frames stepped, events,
    whether the foundation has left branch A near an end).
    """
    M, inside = w.shape[1], matrix.start
    frame_rows = 4 * M * substeps               # the changes of a frame, at most
    found, row = 0, 0
    for f in range(w.shape[0] - 1):
        if row + frame_rows > changes.shape[0] or found + substeps > events.shape[0]:
            return active, f, found, False
        active, count, rows = frame(w[f], v[f], w[f + 1], v[f + 1], dt, substeps, rho, scale,
                                    active, plastic, tries, state, matrix, branches, zone,
                                    work, changes[row:], events[found:])
        for e in range(found, found + count):
            events[e, 0] = f
            events[e, 2] += row
        found, row = found + count, row + rows
        w_c[f] = state.w[inside:inside + M]
        v_c[f] = state.v[inside:inside + M]
        for j in range(edge):
            if zone.branch[j] != law.A or zone.branch[M - 1 - j] != law.A:
                return active, f + 1, found, True
    return active, w.shape[0] - 1, found, False


@numba.njit(cache=True, nogil=True)
def frame(w0, v0, w1, v1, dt, substeps, rho, scale, active, plastic, tries, state, matrix,
          branches, zone, work, changes, events):  # pragma: no cover (compiled)
    """Step w_c over one frame, from sample (w0, v0) to (w1, v1), in place.

    ``substeps`` steps of h = dt / substeps; ``state`` a :class:`Correction`, ``matrix`` a
    :class:`StepMatrix` for that h, ``branches`` a :class:`Branches`, ``zone`` the track's
    nodes as a zone_kernels.ZoneFoundation (switched in place), ``work`` a
    :class:`Workspace`. w_c and its forcing are zero while not ``active``; without
    ``plastic`` no node leaves its branch. A step that leaves its branches is solved again
    up to ``tries`` times (:func:`_settle`). A step with branch changes is an event:
    ``events[e, 1:]`` = (step, first row, count) of its rows (node, from, to) in ``changes``.
    Returns (active, number of events, rows of changes).
    """
    h = dt / substeps
    start = matrix.start
    w_A0, v_A0, w_A, v_A = work.w_A0, work.v_A0, work.w_A, work.v_A
    u0, ud0, u1, ud1 = work.u0, work.ud0, work.u1, work.ud1
    w_A0[:] = w0
    v_A0[:] = v0
    now, spare = state, work.spare
    swapped = False                         # now is the spare buffer, not state
    found, row = 0, 0
    for s in range(substeps):
        hermite(w0, v0, w1, v1, dt, (s + 1) / substeps, w_A, v_A)
        stepped = active                    # the step's end is in spare, else in now
        if active:
            newmark(now, spare, matrix, branches, w_A, v_A, rho, h, u1, ud1)
        elif plastic:
            _settlement(now, start, w_A, v_A, u1, ud1)
        if plastic:
            count = 0
            if _leaves(u1, ud1, branches):
                _settlement(now, start, w_A0, v_A0, u0, ud0)
                moved, count = _settle(now, spare, stepped, matrix, branches, zone, work, w_A,
                                       v_A, scale, rho, h, tries, changes[row:])
                stepped = stepped or moved
                active = active or moved
            if count:
                events[found, 1], events[found, 2], events[found, 3] = s, row, count
                found += 1
                row += count
        if stepped:
            now, spare = spare, now
            swapped = not swapped
        w_A0, w_A = w_A, w_A0
        v_A0, v_A = v_A, v_A0
    if swapped:
        state.w[:] = now.w
        state.v[:] = now.v
        state.a[:] = now.a
    return active, found, row
