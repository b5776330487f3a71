"""The zone's compiled kernels (numba).

A step's system and solve, the steps on fixed branches, the near and far history sums and
the corrections' response off the zone.

They work on plain arrays; zone.py's :class:`~.zone.Zone` owns the state and calls them
(its module doc gives the scheme). ``hermite_peak`` locates a peak on B inside a step for
both time-stepping solvers.
"""
from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from ..model import law

ITERATIONS = 8              # solves of a step while its branches settle, at most
FIXED_POINT = 40            # iterations of a step's system before it is solved directly


class ZoneFoundation(NamedTuple):
    """The zone's foundation as the compiled steps take it, at the zone's nodes (Y,) each.

    ``branch``, ``u_m`` and ``R_m`` are the state, switched in place by the steps; the
    others are the law (law.Foundation's branch stiffnesses, damping, c_S, u_el and
    switch_ratio) and the elastic reference that the Green's functions belong to (the
    track's branch-A stiffness and damping).
    """

    branch: np.ndarray
    u_m: np.ndarray
    R_m: np.ndarray
    k_A: np.ndarray
    k_B: np.ndarray
    k_C: np.ndarray
    k_D: np.ndarray
    c: np.ndarray
    c_S: float
    u_el: float
    switch_ratio: float
    k_elastic: np.ndarray
    c_elastic: np.ndarray


class Weights(NamedTuple):
    """The zone's step weights by lag (:class:`~.green.Kernels`) and the lag-0 ones.

    ``kern_*[l, j, i]``: column j's weight in row i at lag l; ``tail_*[l]`` their diagonal
    beyond omega_max; ``k0*[j, i]``: the lag-0 weights, tails included.
    """

    kern_w: np.ndarray
    kern_v: np.ndarray
    tail_w: np.ndarray
    tail_v: np.ndarray
    k0w: np.ndarray
    k0v: np.ndarray


class EventLog(NamedTuple):
    """Buffers the compiled steps log their events in (:func:`steps`).

    ``events[e]`` = (step, first row, count) of event e's rows (zone index, from, to) in
    ``changes``; ``branches[e]``, ``u_ms[e]``, ``R_ms[e]`` the zone's foundation state after it.
    """

    changes: np.ndarray
    events: np.ndarray
    branches: np.ndarray
    u_ms: np.ndarray
    R_ms: np.ndarray


@numba.vectorize([numba.float64(*[numba.float64] * 5)], cache=True)
def hermite_peak(u0, u1, ud0, ud1, h):  # pragma: no cover (compiled)
    """Largest value of the cubic Hermite interpolant of (u, u_dot) on a step of length h."""
    a = 6 * u0 + 3 * h * ud0 - 6 * u1 + 3 * h * ud1       # u' = (a th^2 + b th + c) / h
    b = -6 * u0 - 4 * h * ud0 + 6 * u1 - 2 * h * ud1
    c = h * ud0
    best = max(u0, u1)
    disc = np.sqrt(max(b * b - 4 * a * c, 0.0))
    roots = np.array([(-b - disc) / (2 * a) if a != 0 else 0.0,
                      (-b + disc) / (2 * a) if a != 0 else 0.0, -c / b if b != 0 else 0.0])
    for th in roots:
        th = min(max(th, 0.0), 1.0)
        h00, h10 = 2 * th ** 3 - 3 * th ** 2 + 1, th ** 3 - 2 * th ** 2 + th
        h01, h11 = -2 * th ** 3 + 3 * th ** 2, th ** 3 - th ** 2
        best = max(best, h00 * u0 + h10 * h * ud0 + h01 * u1 + h11 * h * ud1)
    return best


@numba.njit(cache=True, nogil=True)
def solve(support, coupling, dk, dc, R_h, a_w, a_v, w_n, v_n, k0w,
          k0v):  # pragma: no cover (compiled)
    """g_n of the step's system; w_n, v_n = a + K_0 g_n (written in place).

    g is non-zero only on the support S (the nodes off branch A or with a residual force),
    where g_S = b + C g_S with b = (dk a_w + dc a_v + R_h)_S and C = ``coupling``
    (:func:`_system`). As C is small (its norm 0.006 at one step per sample of
    config/track_response.yaml), the fixed point is iterated to round-off; where it does
    not contract fast enough, (I - C) g_S = b is solved directly. ``k0*[j]`` is column j of
    the lag-0 weights.
    """
    r = support.size
    b = np.empty(r)
    for a in range(r):
        j = support[a]
        b[a] = dk[j] * a_w[j] + dc[j] * a_v[j] + R_h[j]
    g_s = b.copy()
    size = 0.0
    for a in range(r):
        size = max(size, abs(b[a]))
    for _ in range(FIXED_POINT if r else 0):
        new = b + np.dot(coupling, g_s)
        change = np.max(np.abs(new - g_s))
        g_s = new
        if change <= 1e-15 * size:
            break
    else:
        if r:
            g_s = np.linalg.solve(np.eye(r) - coupling, b)
    g_n = np.zeros(a_w.size)
    w_n[:] = a_w
    v_n[:] = a_v
    for a in range(r):
        j = support[a]
        g_n[j] = g_s[a]
        for i in range(w_n.size):
            w_n[i] += k0w[j, i] * g_s[a]
            v_n[i] += k0v[j, i] * g_s[a]
    return g_n, w_n, v_n


@numba.njit(cache=True, nogil=True)
def coefficients(zone):  # pragma: no cover (compiled)
    """(k_A - k, c_A - c, R_h, lower, upper) of the zone's nodes on their branches.

    ``zone`` is a :class:`ZoneFoundation`; k_A and c_A are its elastic reference.
    """
    _, lower, upper, k, R_h = law._state(zone.branch, zone.u_m, zone.R_m, zone.k_A, zone.k_B,
                                         zone.k_C, zone.k_D, zone.u_el, zone.switch_ratio)
    dc = zone.c_elastic - np.where(zone.branch == law.S, zone.c_S, zone.c)
    return zone.k_elastic - k, dc, R_h, lower, upper


@numba.njit(cache=True, nogil=True)
def system(dk, dc, R_h, k0w, k0v):  # pragma: no cover (compiled)
    """(support S, coupling C) of a step's system g = diag(dk) w + diag(dc) w_dot + R_h.

    With w = a + K_0 g and g = 0 off S: g_S = b + C g_S, C = (diag(dk) K_0 + diag(dc)
    K_0')[S, S] (``k0*[j, i]`` = K_0[i, j]).
    """
    support = np.flatnonzero((dk != 0.0) | (dc != 0.0) | (R_h != 0.0))
    r = support.size
    coupling = np.empty((r, r))
    for a in range(r):
        i = support[a]
        for b in range(r):
            j = support[b]
            coupling[a, b] = dk[i] * k0w[j, i] + dc[i] * k0v[j, i]
    return support, coupling


@numba.njit(cache=True, nogil=True)
def settle(n, h, scale, w, v, a_w, a_v, k0w, k0v, zone, support, coupling,
           changes):  # pragma: no cover (compiled)
    """Solve step n, whose end leaves its branch: switch as the law says, until settled.

    Each try solves the step on the branches the last one led to and switches from the
    step's starting state (law._switch) wherever the result crosses the starting bounds
    or passes a peak on B (located on the Hermite cubic); the step ends on the branches
    that reproduce themselves. Updates the zone's foundation state and returns the number
    of changes in ``changes`` with (g_n, w_n, v_n) and the step's (support, coupling).
    """
    branch, u_m, R_m = zone.branch, zone.u_m, zone.R_m
    saved_branch, saved_u_m, saved_R_m = branch.copy(), u_m.copy(), R_m.copy()
    on_b = branch == law.B
    dk, dc, R_h, lower, upper = coefficients(zone)
    Y = a_w.size
    w_n, v_n = np.empty(Y), np.empty(Y)
    count = 0
    for _ in range(ITERATIONS):
        g_n, w_n, v_n = solve(support, coupling, dk, dc, R_h, a_w, a_v, w_n, v_n, k0w, k0v)
        peaking = on_b & (v[n - 1] <= 0.0) & (v_n > 0.0)
        if peaking.any() or np.any(-w_n > upper) or np.any(-w_n < lower):
            branch[:] = saved_branch
            u_m[:] = saved_u_m
            R_m[:] = saved_R_m
            peaks = -w_n
            for i in np.flatnonzero(peaking):
                peaks[i] = hermite_peak(-w[n - 1, i], -w_n[i], -v[n - 1, i], -v_n[i], h)
            count = law._switch(branch, u_m, R_m, zone.k_A, zone.k_B, zone.k_C, zone.k_D,
                                zone.u_el, zone.switch_ratio, -w_n, -v_n, peaks, changes)
        elif count:                             # an earlier try switched: back to the start
            branch[:] = saved_branch
            u_m[:] = saved_u_m
            R_m[:] = saved_R_m
            count = 0
        dk_new, dc_new, R_new, _, _ = coefficients(zone)
        same = np.all(dk_new == dk) and np.all(dc_new == dc)
        settled = same and np.max(np.abs(R_new - R_h)) <= scale
        if not same or np.any((R_new != 0.0) != (R_h != 0.0)):
            support, coupling = system(dk_new, dc_new, R_new, k0w, k0v)
        dk, dc, R_h = dk_new, dc_new, R_new
        if settled:
            break
    # the step's g belongs to the branches it ends on
    g_n, w_n, v_n = solve(support, coupling, dk, dc, R_h, a_w, a_v, w_n, v_n, k0w, k0v)
    return count, g_n, w_n, v_n, support, coupling


@numba.njit(cache=True, nogil=True)
def steps(n, last, n0, sub, h, scale, g, w, v, base_w, base_v, near_w, near_v, weights, zone,
          support, coupling, log):  # pragma: no cover (compiled)
    """Solve the steps n..last of the block that starts at n0, logging their events.

    Step n's state is base (w_A and the far part) plus the sum over the block's earlier
    steps m of the weights of lag n - m (a :class:`Weights`) times g_m, plus the lag-0
    weights times g_n (:func:`solve`). Of that sum, the steps of the block's earlier
    sub-blocks of ``sub`` steps are in ``near_*[n - n0]`` (:func:`push`, at each sub-block's
    end), the current sub-block's are summed here. ``zone`` is the :class:`ZoneFoundation`,
    switched in place. A step whose end leaves its branch is settled by :func:`settle`. A
    step with branch changes is an event, logged in ``log`` (an :class:`EventLog`). The
    steps stop early once it cannot take another event (``changes`` keeps room for 4
    changes a node). Returns the last step solved, the number of events and the (support,
    coupling) the steps end with.
    """
    kern_w, kern_v, tail_w, tail_v, k0w, k0v = weights
    changes, events, branches, u_ms, R_ms = log
    Y = g.shape[1]
    dk, dc, R_h, lower, upper = coefficients(zone)
    on_b = zone.branch == law.B
    a_w, a_v = np.empty(Y), np.empty(Y)
    w_n, v_n = np.empty(Y), np.empty(Y)
    cols, gs = np.empty(Y, dtype=np.int64), np.empty(Y)
    found, row = 0, 0
    while n <= last:
        q = n - n0
        a_w[:] = base_w[q]
        a_v[:] = base_v[q]
        a_w += near_w[q]
        a_v += near_v[q]
        for m in range(n0 + q // sub * sub, n):
            count = nonzero(g[m], cols, gs)
            add(a_w, a_v, kern_w[n - m], kern_v[n - m], tail_w[n - m], tail_v[n - m], cols,
                gs, count)
        g_n, w_n, v_n = solve(support, coupling, dk, dc, R_h, a_w, a_v, w_n, v_n, k0w, k0v)
        count = 0
        leaves = np.any(-w_n > upper) or np.any(-w_n < lower) or np.any(
            on_b & (v[n - 1] <= 0.0) & (v_n > 0.0))
        if leaves:
            count, g_n, w_n, v_n, support, coupling = settle(
                n, h, scale, w, v, a_w, a_v, k0w, k0v, zone, support, coupling, changes[row:])
        w[n], v[n], g[n] = w_n, v_n, g_n
        if q % sub == sub - 1:
            push(n + 1 - sub, n + 1, n0, g, kern_w, kern_v, tail_w, tail_v, near_w, near_v)
        if count:
            events[found, 0], events[found, 1], events[found, 2] = n, row, count
            branches[found], u_ms[found], R_ms[found] = zone.branch, zone.u_m, zone.R_m
            found += 1
            row += count
            on_b = zone.branch == law.B
            if found == events.shape[0] or changes.shape[0] - row < 4 * Y:
                return n, found, support, coupling
        if leaves:                           # new branches, or settled back: new bounds
            dk, dc, R_h, lower, upper = coefficients(zone)
        n += 1
    return last, found, support, coupling


@numba.njit(cache=True, nogil=True)
def nonzero(g_m, cols, gs):  # pragma: no cover (compiled)
    """Write the indices and values of g_m's non-zero entries into cols, gs; their count."""
    count = 0
    for j in range(g_m.size):
        if g_m[j] != 0.0:
            cols[count], gs[count] = j, g_m[j]
            count += 1
    return count


@numba.njit(cache=True, nogil=True)
def add(out_w, out_v, kern_w, kern_v, tail_w, tail_v, cols, gs,
        count):  # pragma: no cover (compiled)
    """Add one lag's weights times g to w and w_dot: out_* += K_*[:, cols] gs (+ the tails).

    ``kern_*[j]`` is column j of the lag's weights, ``tail_*`` their diagonal beyond
    omega_max; the columns go four at a time, so that each pass over the rows reads and
    writes the sums once for four products.
    """
    a = 0
    while a + 4 <= count:
        j1, j2, j3, j4 = cols[a], cols[a + 1], cols[a + 2], cols[a + 3]
        g1, g2, g3, g4 = gs[a], gs[a + 1], gs[a + 2], gs[a + 3]
        w1, w2, w3, w4 = kern_w[j1], kern_w[j2], kern_w[j3], kern_w[j4]
        v1, v2, v3, v4 = kern_v[j1], kern_v[j2], kern_v[j3], kern_v[j4]
        for i in range(out_w.size):
            out_w[i] += w1[i] * g1 + w2[i] * g2 + w3[i] * g3 + w4[i] * g4
            out_v[i] += v1[i] * g1 + v2[i] * g2 + v3[i] * g3 + v4[i] * g4
        a += 4
    while a < count:
        j1, g1 = cols[a], gs[a]
        w1, v1 = kern_w[j1], kern_v[j1]
        for i in range(out_w.size):
            out_w[i] += w1[i] * g1
            out_v[i] += v1[i] * g1
        a += 1
    for a in range(count):
        out_w[cols[a]] += tail_w * gs[a]
        out_v[cols[a]] += tail_v * gs[a]


@numba.njit(cache=True, nogil=True)
def push(m_a, m_b, n0, g, kern_w, kern_v, tail_w, tail_v, near_w,
         near_v):  # pragma: no cover (compiled)
    """Add the steps m_a <= m < m_b's terms to the near sums of the block's later steps.

    ``near_*[q]`` gains sum_m K_{n0 + q - m} g_m for every q with n0 + q >= m_b. By lag
    and then step, so that each lag's weights are read once for the sub-block's steps,
    from the cache.
    """
    B, Y = near_w.shape
    cols, gs = np.empty((m_b - m_a, Y), dtype=np.int64), np.empty((m_b - m_a, Y))
    counts = np.empty(m_b - m_a, dtype=np.int64)
    for m in range(m_a, m_b):
        counts[m - m_a] = nonzero(g[m], cols[m - m_a], gs[m - m_a])
    for lag in range(1, B):
        for m in range(max(m_a, m_b - lag), min(m_b, n0 + B - lag)):
            q, a = m + lag - n0, m - m_a
            add(near_w[q], near_v[q], kern_w[lag], kern_v[lag], tail_w[lag], tail_v[lag],
                cols[a], gs[a], counts[a])


@numba.njit(cache=True, nogil=True)
def hat_sums(out, hat, D, s, h, g, m_a, m_b):  # pragma: no cover (compiled)
    """Add the Laplace transforms of sum_m g_m phi_m over m_a <= m < m_b to out (n, Y).

    By blocks of D's length from m_a: the hat's transform ``hat`` times the block's start
    shift times D's shifts within the block (D[q, k] for step q of the block). Columns of g
    that are zero there are skipped.
    """
    width, n = D.shape
    shift = np.empty(n, dtype=np.complex128)
    for a in range(m_a, m_b, width):
        b = min(m_b, a + width)
        cols = np.flatnonzero(np.sum(g[a:b] != 0.0, axis=0))
        if cols.size == 0:
            continue
        block = np.empty((cols.size, b - a), dtype=np.complex128)
        for c in range(cols.size):
            for q in range(b - a):
                block[c, q] = g[a + q, cols[c]]
        sums = np.dot(block, D[:b - a])             # (cols, n)
        for k in range(n):
            shift[k] = hat[k] * np.exp(-s[k] * (a * h))
        for c in range(cols.size):
            for k in range(n):
                out[k, cols[c]] += shift[k] * sums[c, k]


@numba.njit(cache=True, nogil=True)
def band(w, v, E, S, s, t0):  # pragma: no cover (compiled)
    """Add Re(E F) to w, Re(E s F) to v, F = S e^(s t0): spectra S (n, Y) on E's steps.

    E is in real form ([Re E, -Im E], :func:`_block_transforms`), so that F goes in as
    its real parts over its imaginary parts.
    """
    n, Y = S.shape
    F, Fv = np.empty((2 * n, Y)), np.empty((2 * n, Y))
    for k in range(n):
        lift = np.exp(s[k] * t0)
        for i in range(Y):
            f = S[k, i] * lift
            fv = f * s[k]
            F[k, i], F[n + k, i] = f.real, f.imag
            Fv[k, i], Fv[n + k, i] = fv.real, fv.imag
    w += np.dot(E, F)
    v += np.dot(E, Fv)


@numba.njit(cache=True, nogil=True)
def tail_sums(out, tail, g, upto, n0, cols):  # pragma: no cover (compiled)
    """Add sum over m < upto of tail[n0 + q - m] g[m, j] to out[q, j], for j in cols."""
    reverse = tail[::-1].copy()                     # tail[l] = reverse[top - l]
    top = tail.size - 1
    column = np.empty(upto)
    for j in cols:
        column[:] = g[:upto, j]
        for q in range(out.shape[0]):
            first = top - n0 - q
            out[q, j] += np.dot(reverse[first:first + upto], column)


@numba.njit(numba.void(numba.complex128[:, :], numba.complex128[:, :, :],
                       numba.complex128[:, :], numba.int64[:]), cache=True, nogil=True)
def respond(S, GT, ghat, cols):  # pragma: no cover (compiled)
    """S[k, i] += sum over j in cols of GT[k, j, i] ghat[k, j]: the hats' response at Y."""
    for k in range(S.shape[0]):
        for j in cols:
            x = ghat[k, j]
            for i in range(S.shape[1]):
                S[k, i] += GT[k, j, i] * x
