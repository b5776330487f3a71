"""The nonlinear zone: the candidate nodes' reaction corrections, stepped in time.

Every node's foundation force is its branch-A force plus a correction

    g_j = (k_A,j - k_j) w_j + (c_A,j - c_j) w_dot_j + R_h,j        (branch coefficients, law.py)

which is zero while node j is on branch A with no plastic deformation. The displacement is
then w = w_A + sum_j G_j * g_j exactly (w_A: the all-elastic track under the load; G_j: the
elastic Green's functions, green.py). On the candidate nodes Y this is a Volterra system in
g, stepped on the grid t_n = n h with g piecewise linear between steps:

    w_Y(t_n) = w_A,Y(t_n) + sum_{m <= n} K_{n-m} g_m,

implicit in g_n through the lag-0 weight: on fixed branches g is affine in (w, w_dot), so a
step is one small linear solve, repeated while the branches it leads to change. Switches
happen inside the step as the law defines them (law's switching on the state at t_n); the
reaction is continuous in u at every threshold, so a switch needs no location in time,
except for a peak on B, whose settlement u_m is located on the cubic Hermite interpolant of
(u, u_dot) over the step.

The history splits at the start of the current block of B steps: the hats before it enter
through their Laplace transforms (the far part, one spectral sum per block, the same
band-limited inverse as the weights, so the split is exact), the block's own through the
weights (the near part, fewer than B lags; the terms of the block's earlier sub-blocks are
pushed ahead once per sub-block, :func:`_push`). The steps on fixed branches run compiled
(:func:`_steps`), a step whose end leaves its branch settles in :func:`_settle`.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cache
import threading
import weakref

import numba
import numpy as np

from threadpoolctl import ThreadpoolController

from ..model import law
from .green import Green, hat_transforms
from .events import EDGE_NODES, Event, yielded_at_boundary
from ..linear.track import Track

BLOCK = 128                 # steps per block of the far history
SUB = 16                    # steps per sub-block of the near sums (:func:`_push`)
#: Events the compiled steps log before they hand back to Python (at most a block's steps):
#: a return at every event cost a GIL hand-over each, 20 in a yielding window.
EVENTS = 32
ITERATIONS = 8              # solves of a step while its branches settle, at most
FIXED_POINT = 40            # iterations of a step's system before it is solved directly
TOLERANCE = 1e-12           # on a settled peak's R_h, relative to k_A u_el


@cache
def _blas() -> ThreadpoolController:
    return ThreadpoolController()


class one_blas_thread:  # noqa: N801 - used as a function: ``with one_blas_thread():``
    """Limit BLAS to one thread within a ``with``, from any number of threads at once.

    The zone's and the frames' products are small: threads cost 10-75 times more on this
    scale on a busy 2-core machine (measured). The limit is the process's: it is set when
    the first ``with`` is entered and lifted when the last one is left, whichever threads
    enter them (the zone steps ahead on a thread of its own, :class:`Lookahead`). The
    libraries are found once, not per call.
    """

    _lock = threading.Lock()
    _held = 0
    _limiter = None

    def __enter__(self):
        cls = type(self)
        with cls._lock:
            if cls._held == 0:
                cls._limiter = _blas().limit(limits=1, user_api='blas')
            cls._held += 1
        return self

    def __exit__(self, *exc):
        cls = type(self)
        with cls._lock:
            cls._held -= 1
            if cls._held == 0:
                cls._limiter.restore_original_limits()
                cls._limiter = None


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


@dataclass
class ElasticPart:
    """An elastic interval (interval.Interval) at the zone's nodes: spectra (n, Y), state.

    ``steps``: (w, w_dot) of the interval at the zone's nodes on the step grid from t = 0,
    (K, Y) each, where they are at hand (None: from the spectra).
    """

    T: float
    W: np.ndarray
    V: np.ndarray
    w0: np.ndarray
    v0: np.ndarray
    a0: np.ndarray
    steps: tuple | None = None


@numba.njit(cache=True, nogil=True)
def _solve(support, coupling, dk, dc, R_h, a_w, a_v, w_n, v_n, k0w,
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
def _coefficients(zone):  # pragma: no cover (compiled)
    """(k_A - k, c_A - c, R_h, lower, upper) of the zone's nodes on their branches."""
    (branch, u_m, R_m, fA, fB, fC, fD, c, c_S, u_el, ratio, kA, cA) = zone
    _, lower, upper, k, R_h = law._state(branch, u_m, R_m, fA, fB, fC, fD, u_el, ratio)
    dc = cA - np.where(branch == law.S, c_S, c)
    return kA - k, dc, R_h, lower, upper


@numba.njit(cache=True, nogil=True)
def _system(dk, dc, R_h, k0w, k0v):  # pragma: no cover (compiled)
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
def _settle(n, h, scale, w, v, a_w, a_v, k0w, k0v, zone, support, coupling,
            changes):  # pragma: no cover (compiled)
    """Solve step n, whose end leaves its branch: switch as the law says, until settled.

    Each try solves the step on the branches the last one led to and switches from the
    step's starting state (law._switch) wherever the result crosses the starting bounds
    or passes a peak on B (located on the Hermite cubic); the step ends on the branches
    that reproduce themselves. Updates the zone's foundation state and returns the number
    of changes in ``changes`` with (g_n, w_n, v_n) and the step's (support, coupling).
    """
    branch, u_m, R_m, fA, fB, fC, fD = zone[:7]
    u_el, ratio = zone[9], zone[10]
    saved_branch, saved_u_m, saved_R_m = branch.copy(), u_m.copy(), R_m.copy()
    on_b = branch == law.B
    dk, dc, R_h, lower, upper = _coefficients(zone)
    Y = a_w.size
    w_n, v_n = np.empty(Y), np.empty(Y)
    count = 0
    for _ in range(ITERATIONS):
        g_n, w_n, v_n = _solve(support, coupling, dk, dc, R_h, a_w, a_v, w_n, v_n, k0w, k0v)
        peaking = on_b & (v[n - 1] <= 0.0) & (v_n > 0.0)
        if peaking.any() or np.any(-w_n > upper) or np.any(-w_n < lower):
            branch[:] = saved_branch
            u_m[:] = saved_u_m
            R_m[:] = saved_R_m
            peaks = -w_n
            for i in np.flatnonzero(peaking):
                peaks[i] = hermite_peak(-w[n - 1, i], -w_n[i], -v[n - 1, i], -v_n[i], h)
            count = law._switch(branch, u_m, R_m, fA, fB, fC, fD, u_el, ratio, -w_n, -v_n,
                                peaks, changes)
        elif count:                             # an earlier try switched: back to the start
            branch[:] = saved_branch
            u_m[:] = saved_u_m
            R_m[:] = saved_R_m
            count = 0
        dk_new, dc_new, R_new, _, _ = _coefficients(zone)
        same = np.all(dk_new == dk) and np.all(dc_new == dc)
        settled = same and np.max(np.abs(R_new - R_h)) <= scale
        if not same or np.any((R_new != 0.0) != (R_h != 0.0)):
            support, coupling = _system(dk_new, dc_new, R_new, k0w, k0v)
        dk, dc, R_h = dk_new, dc_new, R_new
        if settled:
            break
    # the step's g belongs to the branches it ends on
    g_n, w_n, v_n = _solve(support, coupling, dk, dc, R_h, a_w, a_v, w_n, v_n, k0w, k0v)
    return count, g_n, w_n, v_n, support, coupling


@numba.njit(cache=True, nogil=True)
def _steps(n, last, n0, sub, h, scale, g, w, v, base_w, base_v, near_w, near_v, kern_w, kern_v,
           tail_w, tail_v, k0w, k0v, zone, support, coupling, changes, events, branches, u_ms,
           R_ms):  # pragma: no cover (compiled)
    """Solve the steps n..last of the block that starts at n0, logging their events.

    Step n's state is base (w_A and the far part) plus the sum over the block's earlier
    steps m of the weights of lag n - m (``kern_*[l, j, i]``: column j's weight in row i;
    ``tail_*[l]`` on the diagonal) times g_m, plus the lag-0 weights times g_n
    (:func:`_solve`). Of that sum, the steps of the block's earlier sub-blocks of ``sub``
    steps are in ``near_*[n - n0]`` (:func:`_push`, at each sub-block's end), the current
    sub-block's are summed here. A step whose end leaves its branch is settled by
    :func:`_settle`. A step with branch changes is an event: ``events[e]`` = (step, first
    row, count) of its rows (zone index, from, to) in ``changes``, and ``branches[e]``,
    ``u_ms[e]``, ``R_ms[e]`` the zone's foundation state after it. The steps stop early once these
    cannot take another event (``changes`` keeps room for 4 changes a node). Returns the
    last step solved, the number of events and the (support, coupling) the steps end with.
    """
    Y = g.shape[1]
    dk, dc, R_h, lower, upper = _coefficients(zone)
    on_b = zone[0] == law.B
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
            count = _nonzero(g[m], cols, gs)
            _add(a_w, a_v, kern_w[n - m], kern_v[n - m], tail_w[n - m], tail_v[n - m], cols,
                 gs, count)
        g_n, w_n, v_n = _solve(support, coupling, dk, dc, R_h, a_w, a_v, w_n, v_n, k0w, k0v)
        count = 0
        leaves = np.any(-w_n > upper) or np.any(-w_n < lower) or np.any(
            on_b & (v[n - 1] <= 0.0) & (v_n > 0.0))
        if leaves:
            count, g_n, w_n, v_n, support, coupling = _settle(
                n, h, scale, w, v, a_w, a_v, k0w, k0v, zone, support, coupling, changes[row:])
        w[n], v[n], g[n] = w_n, v_n, g_n
        if q % sub == sub - 1:
            _push(n + 1 - sub, n + 1, n0, g, kern_w, kern_v, tail_w, tail_v, near_w, near_v)
        if count:
            events[found, 0], events[found, 1], events[found, 2] = n, row, count
            branches[found], u_ms[found], R_ms[found] = zone[0], zone[1], zone[2]
            found += 1
            row += count
            on_b = zone[0] == law.B
            if found == events.shape[0] or changes.shape[0] - row < 4 * Y:
                return n, found, support, coupling
        if leaves:                           # new branches, or settled back: new bounds
            dk, dc, R_h, lower, upper = _coefficients(zone)
        n += 1
    return last, found, support, coupling


@numba.njit(cache=True, nogil=True)
def _nonzero(g_m, cols, gs):  # pragma: no cover (compiled)
    """Write the indices and values of g_m's non-zero entries into cols, gs; their count."""
    count = 0
    for j in range(g_m.size):
        if g_m[j] != 0.0:
            cols[count], gs[count] = j, g_m[j]
            count += 1
    return count


@numba.njit(cache=True, nogil=True)
def _add(out_w, out_v, kern_w, kern_v, tail_w, tail_v, cols, gs,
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
def _push(m_a, m_b, n0, g, kern_w, kern_v, tail_w, tail_v, near_w,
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
        counts[m - m_a] = _nonzero(g[m], cols[m - m_a], gs[m - m_a])
    for lag in range(1, B):
        for m in range(max(m_a, m_b - lag), min(m_b, n0 + B - lag)):
            q, a = m + lag - n0, m - m_a
            _add(near_w[q], near_v[q], kern_w[lag], kern_v[lag], tail_w[lag], tail_v[lag],
                 cols[a], gs[a], counts[a])


@numba.njit(cache=True, nogil=True)
def _hat_sums(out, hat, D, s, h, g, m_a, m_b):  # pragma: no cover (compiled)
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
def _band(w, v, E, S, s, t0):  # pragma: no cover (compiled)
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
def _tail_sums(out, tail, g, upto, n0, cols):  # pragma: no cover (compiled)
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
def _respond(S, GT, ghat, cols):  # pragma: no cover (compiled)
    """S[k, i] += sum over j in cols of GT[k, j, i] ghat[k, j]: the hats' response at Y."""
    for k in range(S.shape[0]):
        for j in cols:
            x = ghat[k, j]
            for i in range(S.shape[1]):
                S[k, i] += GT[k, j, i] * x


@dataclass
class Checkpoint:
    """What stepping changes in a zone, as it was after step ``n`` (:meth:`Zone.checkpoint`).

    ``state`` is the zone's foundation state (branch, u_m, R_m); ``events`` the number of
    events recorded until then.
    """

    n: int
    block: int
    n0: int
    folded: int
    base: tuple
    near: tuple
    ghat_far: np.ndarray
    S: np.ndarray
    active: np.ndarray
    system: tuple
    state: tuple
    events: int


class Lookahead:
    """The zone stepped ahead window by window on a thread of its own, to the passage's end.

    From the zone's current step the thread advances it to each of ``ends`` in turn and
    keeps what the frames of the window that ends there need: the zone's checkpoint and the
    hats' transforms (None while no correction has acted). It keeps ``depth`` of them at
    most, so that it waits while the caller is that far behind. The steps run compiled
    without the GIL, so that on a second core they overlap the frames' assembly and
    whatever the caller does between calls. Until :meth:`join` has returned, nothing else
    may step the zone or read what it steps beyond a step taken: its solution (w, v) up to
    that step, its events up to the checkpoint's count. A Lookahead that is dropped stops
    after its current window.
    """

    def __init__(self, zone: 'Zone', ends, depth: int):
        self._state = state = _Ahead(depth)
        ends = list(ends)
        self._last = ends[-1] if ends else None
        self._thread = threading.Thread(target=state.run, args=(zone, ends), daemon=True,
                                        name='transrad zone lookahead')
        weakref.finalize(self, state.stop)
        self._thread.start()

    def take(self, end: int) -> tuple[Checkpoint, np.ndarray | None]:
        """Return (checkpoint, hats) at step ``end`` once stepped; forget the earlier ones.

        Raises the error the steps met before ``end``, if any.
        """
        state = self._state
        with state.ready:
            state.ready.wait_for(lambda: end in state.kept or state.finished)
            for older in [e for e in state.kept if e < end]:
                del state.kept[older]
            state.ready.notify_all()
            if end in state.kept:
                return state.kept[end]
        self.join()
        raise RuntimeError(f'the lookahead was not asked to step to {end}')

    def last(self) -> tuple[Checkpoint, np.ndarray | None] | None:
        """Return what :meth:`take` gives at the last end once stepped there, else None.

        Does not wait, and forgets nothing.
        """
        state = self._state
        with state.ready:
            return state.kept.get(self._last)

    def join(self, raise_error: bool = True) -> None:
        """Stop after the current window; raise the error the steps met, if ``raise_error``."""
        self._state.stop()
        self._thread.join()
        if raise_error and self._state.error is not None:
            raise self._state.error


class _Ahead:
    """The state a :class:`Lookahead` shares with its thread, which must not hold the former.

    A Lookahead dropped with its owner (the zone does not refer back to its passage) is
    freed, and its finalizer stops the thread.
    """

    def __init__(self, depth: int):
        self.depth = depth
        self.ready = threading.Condition()
        self.kept: dict[int, tuple] = {}
        self.stopped = self.finished = False
        self.error = None

    def stop(self) -> None:
        with self.ready:
            self.stopped = True
            self.ready.notify_all()

    def run(self, zone: 'Zone', ends: list[int]) -> None:
        """Step the zone to each end in turn, keeping what the frames need at each."""
        try:
            for end in ends:
                with self.ready:
                    self.ready.wait_for(lambda: self.stopped or len(self.kept) < self.depth)
                    if self.stopped:
                        return
                zone.advance(end)
                checkpoint = zone.checkpoint()
                hats = zone.hats() if checkpoint.active.any() else None
                with self.ready:
                    self.kept[end] = (checkpoint, hats)
                    self.ready.notify_all()
        except Exception as error:  # noqa: B902 - raised again by take() and join()
            self.error = error
        finally:
            with self.ready:
                self.finished = True
                self.ready.notify_all()


def _block_transforms(g, h: float) -> tuple[np.ndarray, ...]:
    """Return the hat's transform, its right half's less it, a block's E (B, 2n), D (B, n).

    E takes spectra to a block's steps (real form: Re(E F) = [Re E, -Im E] [Re F; Im F]),
    D shifts a hat to its step in the block.
    """
    hat, _, right = hat_transforms(g.s, h)
    q = np.arange(BLOCK)
    E = np.exp(np.outer(q * h, g.s)) * (g.weights * g.domega / np.pi)
    return hat, right - hat, np.hstack([E.real, -E.imag]), np.exp(-np.outer(q * h, g.s))


class Zone:
    """The candidate nodes Y, their foundation state and the history of their corrections.

    ``elastic()`` returns the elastic interval that holds w_A now, restricted to Y
    (:class:`ElasticPart`).
    """

    def __init__(self, track: Track, green: Green, nodes: np.ndarray,
                 foundation: law.Foundation, h: float, steps: int, elastic):
        self.track, self.h, self.elastic = track, h, elastic
        self.nodes = np.asarray(nodes)
        Y = self.nodes.size
        self.exterior = green.exterior(self.nodes)
        self._GT = green.among(self.nodes)                            # [k, j, i], shared
        kern = green.kernels(self.nodes, self._GT, h, BLOCK - 1, steps + BLOCK)
        # by column, as the kernels: _kern_w[l, j, i] = K_l[i, j]
        self._kern_w, self._kern_v = kern.w, kern.v
        eye = np.eye(Y)
        self._k0w = kern.w[0] + kern.tail_w[0] * eye
        self._k0v = kern.v[0] + kern.tail_v[0] * eye
        self._tails = (kern.tail_w, kern.tail_v)
        # the first step's hat is its right half: its weights less the whole hat's
        self._first = (kern.w_first, kern.v_first)
        self._tail_first = (kern.tail_w_first, kern.tail_v_first)
        self.sub = law.Foundation(k={b: foundation.k[b][self.nodes] for b in 'ABCD'},
                                  c=foundation.c[self.nodes], c_S=foundation.c_S,
                                  u_el=foundation.u_el, switch_ratio=foundation.switch_ratio)
        self.sub.branch = foundation.branch[self.nodes].copy()
        self.sub.u_m = foundation.u_m[self.nodes].copy()
        self.sub.R_m = foundation.R_m[self.nodes].copy()
        # the reference is the track's elastic operator, which G belongs to
        self.kA, self.cA = track.k['A'][self.nodes], track.c[self.nodes]
        self.scale = TOLERANCE * float(np.max(self.kA, initial=0.0)) * foundation.u_el
        self.w = np.zeros((steps + 1, Y))
        self.v = np.zeros((steps + 1, Y))
        self.g = np.zeros((steps + 1, Y))
        g = track.grid
        self._hat, self._right, self._E, self._D = green.derived(
            ('block', h, BLOCK), lambda: _block_transforms(g, h))
        self.ghat_far = np.zeros((g.n, Y), dtype=complex)     # hats m < folded
        self.S = np.zeros((g.n, Y), dtype=complex)             # their response at Y
        self.folded = 0
        self._near = (np.zeros((BLOCK, Y)), np.zeros((BLOCK, Y)))  # the earlier sub-blocks'
        self.block, self.n0 = -1, 0
        self.n = 0                                             # last step solved
        self.events: list[Event] = []
        self.states: list = []                     # (t, branch, u_m, R_m) after each event
        self.active = np.zeros(Y, dtype=bool)                  # g has been non-zero
        self.edge = (self.nodes < EDGE_NODES) | (self.nodes >= track.M - EDGE_NODES)
        _blas()                     # its libraries found now, not in the first step

    def start(self, w0: np.ndarray, v0: np.ndarray) -> None:
        """Take the state at t = 0 (at Y) and its correction under the current branches."""
        sub = self.sub
        k, c, R_h = sub.coefficients()
        # the compiled steps work on the zone's foundation arrays in place
        self._state = (sub.branch, sub.u_m, sub.R_m, *(sub.k[b] for b in 'ABCD'), sub.c,
                       float(sub.c_S), float(sub.u_el), float(sub.switch_ratio), self.kA,
                       self.cA)
        self._system = _system(self.kA - k, self.cA - c, R_h, self._k0w, self._k0v)
        Y = self.nodes.size          # a block's events, logged by the compiled steps
        self._changes = np.zeros((16 * Y, 3), dtype=np.int64)   # 4 changes a node, 4 times
        self._events = np.zeros((EVENTS, 3), dtype=np.int64)
        self._after = (np.zeros((EVENTS, Y), dtype=np.int8), np.zeros((EVENTS, Y)),
                       np.zeros((EVENTS, Y)))
        self.w[0], self.v[0] = w0, v0
        self.base_w, self.base_v = self.w[:1], self.v[:1]
        self._steps(1, 0)           # compiled now (or loaded from numba's cache), not later
        self.g[0] = (self.kA - k) * w0 + (self.cA - c) * v0 + R_h
        self.active |= self.g[0] != 0

    # -- history ---------------------------------------------------------------------------
    def _hats(self, m_a: int, m_b: int) -> np.ndarray:
        """Laplace transforms of sum_m g_m phi_m over m_a <= m < m_b at every frequency."""
        out = np.zeros((self.track.grid.n, self.nodes.size), dtype=complex)
        _hat_sums(out, self._hat, self._D, self.track.grid.s, self.h, self.g, m_a, m_b)
        if m_a == 0 < m_b:
            out += self._right[:, None] * self.g[0]
        return out

    def _fold(self, upto: int) -> None:
        """Move the hats m < upto into the far part."""
        if upto <= self.folded:
            return
        ghat = self._hats(self.folded, upto)
        self.folded = upto
        cols = np.flatnonzero(self.active)           # (the hats are zero elsewhere)
        if cols.size:
            self.ghat_far += ghat
            _respond(self.S, self._GT, ghat, cols)

    def hats(self) -> np.ndarray:
        """Return the transforms of every solved step's hat (the newest one whole), (n, Y).

        BLAS on one thread, as in :meth:`advance` (the lookahead calls it after that).
        """
        with one_blas_thread():
            return self.ghat_far + self._hats(self.folded, self.n + 1)

    def _far(self, n0: int, count: int) -> tuple[np.ndarray, np.ndarray]:
        """Return w_A plus the far part at Y on the steps n0..n0+count-1.

        The band part is a product of the block's exponentials with the spectra; the
        Green's functions' tails (on the diagonal) are a product with their Toeplitz matrix.
        """
        s = self.track.grid.s
        iv = self.elastic()
        t0 = n0 * self.h
        n = n0 + np.arange(count)
        E = self._E[:count]
        if iv.steps is not None:            # w_A from its samples
            w, v = np.zeros((2, count, self.nodes.size))
            inside = n < len(iv.steps[0])           # (the block past the last step)
            w[inside], v[inside] = iv.steps[0][n[inside]], iv.steps[1][n[inside]]
        else:                               # from its spectra, since its start iv.T
            lift = np.exp(s * (t0 - iv.T))[:, None]
            Fw, Fv = iv.W * lift, iv.V * lift
            tl = t0 + self.h * np.arange(count) - iv.T
            Ia, Ib = self.track.grid.correction(tl)
            w = E @ np.concatenate([Fw.real, Fw.imag]) + Ia[:, None] * iv.w0 + Ib[:, None] * iv.v0
            v = E @ np.concatenate([Fv.real, Fv.imag]) + Ia[:, None] * iv.v0 + Ib[:, None] * iv.a0
            at0 = np.abs(tl) < 1e-12        # the transform gives the mean of the jump there
            w[at0], v[at0] = iv.w0, iv.v0
        if self.folded and self.active.any():     # the folded hats: band, tails tail[n - m]
            cols = np.flatnonzero(self.active)
            _band(w, v, E, self.S, s, t0)
            for out, tail in zip((w, v), self._tails):
                _tail_sums(out, tail, self.g, self.folded, n0, cols)
        g0 = self.g[0]
        if np.any(g0):
            for out, tail in zip((w, v), self._tail_first):
                out += tail[n, None] * g0
            if self.n0 == 0:                     # the near sums take m = 0 whole
                for out, first in zip((w, v), self._first):
                    out[n > 0] += g0 @ first[n[n > 0]]
        return np.ascontiguousarray(w), np.ascontiguousarray(v)

    def _start_block(self, b: int) -> None:
        self.block, self.n0 = b, b * BLOCK
        for near in self._near:
            near[...] = 0.0
        self._fold(self.n0)
        self.base_w, self.base_v = self._far(self.n0, BLOCK)

    def refresh_elastic(self, after: float) -> None:
        """Recompute this block's w_A for steps later than ``after`` [s] (a speed change)."""
        if self.block < 0:
            return
        later = (self.n0 + np.arange(BLOCK)) * self.h > after
        if later.any():
            q0 = int(np.argmax(later))
            self.base_w[q0:], self.base_v[q0:] = self._far(self.n0 + q0, BLOCK - q0)

    # -- stepping --------------------------------------------------------------------------
    def advance(self, n_stop: int) -> None:
        """Solve the steps up to n_stop (inclusive), BLAS on one thread."""
        with one_blas_thread():
            self._advance(min(n_stop, self.w.shape[0] - 1))

    def _advance(self, n_stop: int) -> None:
        while self.n < n_stop:
            n = self.n + 1
            b = n // BLOCK
            if b != self.block:
                self._start_block(b)
            last = min(n_stop, (b + 1) * BLOCK - 1)
            done, found = self._steps(n, last)
            self.active |= np.any(self.g[n:done + 1] != 0, axis=0)
            self.n = done
            for e in range(found):
                self._record(e)

    def _steps(self, n: int, last: int) -> tuple[int, int]:
        done, found, *self._system = _steps(
            n, last, self.n0, SUB, self.h, self.scale, self.g, self.w, self.v, self.base_w,
            self.base_v, *self._near, self._kern_w, self._kern_v, *self._tails, self._k0w,
            self._k0v, self._state, *self._system, self._changes, self._events, *self._after)
        return done, found

    def _record(self, e: int) -> None:
        """Keep the steps' e-th logged event: its branch changes and the state after it."""
        n, row, count = (int(x) for x in self._events[e])
        moves = [(int(self.nodes[i]), int(a), int(b))
                 for i, a, b in self._changes[row:row + count]]
        self.events.append(Event(t=n * self.h, nodes=sorted({m[0] for m in moves}),
                                 changes=moves))
        branch, u_m, R_m = (part[e].copy() for part in self._after)
        self.states.append((n * self.h, branch, u_m, R_m))
        if np.any(self.edge & (branch != law.A)):
            raise yielded_at_boundary(self.track.x[self.nodes[branch != law.A]], self.track.L)

    def checkpoint(self) -> Checkpoint:
        """Return the state that stepping on changes, to go back to with :meth:`restore`."""
        sub = self.sub
        return Checkpoint(self.n, self.block, self.n0, self.folded, (self.base_w, self.base_v),
                          tuple(near.copy() for near in self._near), self.ghat_far.copy(),
                          self.S.copy(), self.active.copy(),
                          tuple(self._system), (sub.branch.copy(), sub.u_m.copy(),
                                                sub.R_m.copy()), len(self.events))

    def restore(self, checkpoint: Checkpoint) -> None:
        """Go back to a checkpoint: the later steps are solved again when advanced to."""
        cp = checkpoint
        self.n, self.block, self.n0, self.folded = cp.n, cp.block, cp.n0, cp.folded
        self.base_w, self.base_v = cp.base
        for now, then in zip(self._near, cp.near):
            now[...] = then
        self.ghat_far[...], self.S[...], self.active[...] = cp.ghat_far, cp.S, cp.active
        self._system = list(cp.system)
        sub = self.sub
        for now, then in zip((sub.branch, sub.u_m, sub.R_m), cp.state):
            now[...] = then                 # in place: the compiled steps hold these arrays
        del self.events[cp.events:]
        del self.states[cp.events:]

    def write_back(self, foundation: law.Foundation, checkpoint: Checkpoint) -> None:
        """Copy the zone's foundation state at a checkpoint into the track-wide one."""
        branch, u_m, R_m = checkpoint.state
        foundation.branch[self.nodes] = branch
        foundation.u_m[self.nodes] = u_m
        foundation.R_m[self.nodes] = R_m
