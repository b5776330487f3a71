"""Green's functions of the all-elastic track and their step-grid convolution weights.

G_j(s) = Z_A(s)^-1 e_j is the Laplace-domain response of every node to a unit force density
at node j, for the track with every node on branch A and the semi-infinite ends: the
columns of the elastic operator's inverse. It does not depend on the load's speed and needs
no boundary history (the track is at rest before the force). In time it is inverted on the
frequency grid of the track (Sect. 2.2) with the high-frequency correction of its 1/(rho s^2)
asymptote at node j (Eqs. 30-33), exactly as an interval's initial velocity e_j / rho.

A force g_j(t) that is piecewise linear between the steps t_m = m h, g = sum_m g_m phi_m with
hat functions phi_m, gives the displacement sum_m g_m (G * phi_m)(t). On the step grid these
are convolution weights of the lag n - m (:class:`Kernels`), and the Laplace transforms of
the hats are exact (:func:`hat_transforms`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from ..linear.track import Track

SERIES_BELOW = 0.5          # |s h| below which the half hats' transforms use their series
BATCH = 16                  # sources at a time while making the step weights
COLUMNS_KEPT = 2e9          # [bytes] of Green's columns kept beyond a candidate set's set-up
QUADRATURE = np.polynomial.legendre.leggauss(8)
# the corrections' field off the sources, as the frames take it (Exterior): its rounding,
# 1.3e-7 of max|w| at dx 0.04 m, is far below the band limit's precursor that windows of
# frames differ by (1e-4); twice as fast as double precision, and half the memory
FIELD_DTYPE = np.float32


def _half_hat(x: np.ndarray) -> np.ndarray:
    """(e^x - 1 - x) / x^2 for complex x, with its Taylor series near 0."""
    out = np.empty_like(x)
    small = np.abs(x) < SERIES_BELOW
    xs = x[small]
    term = np.full_like(xs, 0.5)
    total = term.copy()
    for k in range(3, 20):
        term = term * xs / k
        total += term
    out[small] = total
    xl = x[~small]
    out[~small] = (np.exp(xl) - 1.0 - xl) / xl ** 2
    return out


def hat_transforms(s: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Laplace transforms of the hats about t = 0: whole, left half, right half.

    The whole hat is 1 - |t|/h on [-h, h]; its left half lives on [-h, 0] (the newest step's
    force, seen at its own time), its right half on [0, h] (the first step's).
    """
    z = 0.5 * s * h
    whole = h * (np.sinh(z) / z) ** 2
    return whole, h * _half_hat(s * h), h * _half_hat(-s * h)


@dataclass
class Kernels:
    """Weights of g_m in w and w_dot at step n, by lag l = n - m (sources j, receivers i).

    ``w[l, j, i]``, ``v[l, j, i]`` for l = 0..L (each source's weights contiguous): the
    band-limited inverse of G_ij times the hat's transform; lag 0 is the left half hat (the
    step's own force), lags >= 1 the whole hat; ``w_first``, ``v_first`` what m = 0's hat,
    its right half only, changes in them (the right half's weights less the whole's).
    ``tail_w``, ``tail_v`` (by lag up to the run's last step) and ``tail_w_first``,
    ``tail_v_first`` are the same for the asymptote's part beyond omega_max, I_b / rho and
    I_a / rho, on the diagonal only.
    """

    w: np.ndarray
    v: np.ndarray
    w_first: np.ndarray
    v_first: np.ndarray
    tail_w: np.ndarray
    tail_v: np.ndarray
    tail_w_first: np.ndarray
    tail_v_first: np.ndarray


@numba.njit(numba.void(numba.float32[:, ::1], numba.int64, numba.float32[:, :, ::1],
                       numba.float32[:, :, ::1], numba.complex128[:, :, ::1],
                       numba.complex128[:, ::1]), cache=True, nogil=True)
def _field(W, first, U_re, U_im, V, forces):  # pragma: no cover (compiled)
    """W[k (n + k), first + x] = Re (Im) (U[k].T @ (V[k] @ forces[k]))[x] at each k < n.

    U by its real and imaginary parts, so that the loop over x is one of real products;
    V @ forces in double precision. The arrays are C-contiguous (the signature says so):
    typed as of any layout, the loop over x was not vectorised, 6-9 ms a window of Fig. 8's
    exterior field at dx 0.04 m against 3.2-3.9 ms.
    """
    n, rank, sources = V.shape[0], V.shape[1], V.shape[2]
    rows = U_re.shape[2]
    c_re, c_im = np.empty(rank, dtype=np.float32), np.empty(rank, dtype=np.float32)
    for k in range(n):
        for q in range(rank):
            acc = 0j
            for j in range(sources):
                acc += V[k, q, j] * forces[k, j]
            c_re[q], c_im[q] = acc.real, acc.imag
        w_re = W[k, first:first + rows]
        w_im = W[n + k, first:first + rows]
        w_re[:] = 0.0
        w_im[:] = 0.0
        for q in range(rank):
            a, b = c_re[q], c_im[q]
            u_re, u_im = U_re[k, q], U_im[k, q]
            for x in range(rows):
                w_re[x] += u_re[x] * a - u_im[x] * b
                w_im[x] += u_re[x] * b + u_im[x] * a


@dataclass
class Exterior:
    """The columns at a run of non-source nodes ``rows``: G[rows, :](s_k) = U[k].T @ V[k].

    ``rows`` are consecutive nodes. U is held by its real and imaginary parts in single
    precision (``FIELD_DTYPE``), V in double.
    """

    rows: np.ndarray
    U_re: np.ndarray        # (n, rank, len(rows))
    U_im: np.ndarray
    V: np.ndarray           # (n, rank, sources)

    @property
    def rank(self) -> int:
        """How many solutions the factors span, the same at every frequency."""
        return self.V.shape[1]

    def field(self, W: np.ndarray, forces: np.ndarray) -> None:
        """Write the response at ``rows`` to forces (n, sources) at the sources into W.

        W (2n, M) of ``FIELD_DTYPE`` holds the spectra's real parts over their imaginary
        parts, the form that :meth:`~.laplace.FrequencyGrid.inverse_at` takes without a
        copy; its other columns are left as they are.
        """
        _field(W, int(self.rows[0]), self.U_re, self.U_im, self.V, forces)


class Green:
    """The elastic track's Green's functions, one column per node, computed when first asked."""

    def __init__(self, track: Track):
        self.track = track
        self._columns: dict[int, np.ndarray] = {}
        self._kept: tuple[bytes, dict] = (b'', {})     # what one candidate set needs
        self._derived: dict = {}

    def derived(self, key, make):
        """Return ``make()``, made once per ``key`` for this track: shared, not to be written."""
        if key not in self._derived:
            made = make()
            for part in made if isinstance(made, tuple) else (made,):
                part.flags.writeable = False
            self._derived[key] = made
        return self._derived[key]

    def _of(self, nodes: np.ndarray) -> dict:
        """Return the cache of one candidate set; a new set replaces the last one.

        One is kept, and the columns of its nodes only: the Green's functions among 360
        nodes at 2000 Hz alone take 3 GB.
        """
        key = np.asarray(nodes, dtype=np.int64).tobytes()
        if self._kept[0] != key:
            keep = {int(j) for j in nodes}
            self._columns = {j: c for j, c in self._columns.items() if j in keep}
            self._kept = (key, {})
        return self._kept[1]

    def columns(self, nodes: np.ndarray) -> list[np.ndarray]:
        """G_j(s) at every node for each source node j: (n, M) complex arrays, cached.

        Frequency-major, so that a run of receivers is a contiguous row at each frequency.
        """
        tr = self.track
        new = [int(j) for j in nodes if int(j) not in self._columns]
        for start in range(0, len(new), 8):
            batch = new[start:start + 8]
            F = np.zeros((tr.M, len(batch), tr.grid.n), dtype=complex)
            F[batch, np.arange(len(batch))] = 1.0
            X = tr.factors.solve(F, tr.c, tr.k['A'])
            for q, j in enumerate(batch):
                self._columns[j] = np.ascontiguousarray(X[:, q].T)
        return [self._columns[int(j)] for j in nodes]

    def among(self, nodes: np.ndarray) -> np.ndarray:
        """G_ij(s) among the given nodes, indexed [k, j, i]: (n, len(nodes), len(nodes)).

        Each source's column (j) is contiguous in the receivers (i). Cached with ``nodes``
        (:meth:`_of`): the array is shared, not to be written to.
        """
        cache = self._of(nodes)
        if 'among' not in cache:
            G = np.empty((self.track.grid.n, len(nodes), len(nodes)), dtype=complex)
            for j, col in enumerate(self.columns(nodes)):
                G[:, j] = col[:, nodes]
            cache['among'] = G
            self._release(cache)
        return cache['among']

    def exterior(self, nodes: np.ndarray) -> list['Exterior']:
        """Exact low-rank factors of the columns of ``nodes`` at every other node, by run.

        Off the source nodes the field solves the track's homogeneous difference equation.
        On a maximal run R of other nodes, Z's rows R reach R and a few source nodes B
        only (4 beside the end of a run of sources: the 9-point stencil), so that for every
        source G[R, :] = -Z[R, R]^-1 Z[R, B] G[B, :] = G[R, B] G[B, B]^-1 G[B, :]. With
        G[R, B] = Q T (QR at each frequency) U is Q and V = T G[B, B]^-1 G[B, :], from G
        among the sources (the condition number of G[B, B] is up to 2.3e5 at dx 0.04 m; the
        field to 4e-13 of its largest value against the columns in double precision,
        measured). Cached with ``nodes`` (:meth:`_of`).
        """
        cache = self._of(nodes)
        if 'exterior' not in cache:
            cache['exterior'] = self._factor_exterior(nodes)
            self._release(cache)
        return cache['exterior']

    def _release(self, cache: dict) -> None:
        """Drop the columns over ``COLUMNS_KEPT`` bytes once the set's arrays are made.

        The set's Green's functions among it and its exterior factors are all that a zone
        needs; a new set makes its columns again (40 ms each at 2000 Hz).
        """
        if 'among' in cache and 'exterior' in cache and self._columns:
            col = next(iter(self._columns.values()))
            if col.nbytes * len(self._columns) > COLUMNS_KEPT:
                self._columns = {}

    def _factor_exterior(self, nodes: np.ndarray) -> list['Exterior']:
        tr = self.track
        nodes = np.asarray(nodes)
        others = np.ones(tr.M, dtype=bool)
        others[nodes] = False
        index = np.flatnonzero(others)
        out = []
        if nodes.size == 0:
            return out
        G = self.among(nodes)                                   # [k, j, i]: i <- j
        for rows in np.split(index, np.flatnonzero(np.diff(index) > 1) + 1):
            if not rows.size:
                continue
            B = np.flatnonzero(np.isin(nodes, tr.op.coupled(rows)))     # positions in Y
            run = slice(int(rows[0]), int(rows[-1]) + 1)
            # G[R, B] = Q T, Q orthonormal: single precision costs U its rounding only
            Q, T = np.linalg.qr(np.stack([col[:, run] for col in self.columns(nodes[B])], -1))
            G_BB = G[:, B][:, :, B].transpose(0, 2, 1)           # [k, receiver, source]
            V = T @ np.linalg.solve(G_BB, G[:, :, B].transpose(0, 2, 1))   # (n, |B|, Y)
            U = Q.transpose(0, 2, 1)                                        # (n, |B|, rows)
            out.append(Exterior(rows.astype(np.int64),
                                np.ascontiguousarray(U.real, FIELD_DTYPE),
                                np.ascontiguousarray(U.imag, FIELD_DTYPE), V))
        return out

    def kernels(self, nodes: np.ndarray, spectra: np.ndarray, h: float, lags: int,
                steps: int) -> Kernels:
        """Step-grid weights among ``nodes`` from their ``spectra`` (:meth:`among`).

        The band part up to ``lags``, the tails up to ``steps``; cached by the arguments
        other than ``spectra`` (which ``nodes`` determine: :meth:`among`), with ``nodes``.
        """
        cache = self._of(nodes)
        if (h, lags, steps) not in cache:
            cache[h, lags, steps] = self._weights(nodes, spectra, h, lags, steps)
        return cache[h, lags, steps]

    def _weights(self, nodes, spectra, h, lags, steps) -> Kernels:
        g = self.track.grid
        whole, left, right = hat_transforms(g.s, h)
        t = h * np.arange(lags + 1)
        Y = len(nodes)
        factors = {'w': whole, 'v': whole * g.s, 'w0': left, 'v0': left * g.s,
                   'w_first': right, 'v_first': right * g.s}
        times = {key: t[:1] if key in ('w0', 'v0') else t for key in factors}
        out = {key: np.empty((times[key].size, Y, Y)) for key in factors}
        for a in range(0, Y, BATCH):          # by sources: no (n, Y, Y) temporary
            b = min(Y, a + BATCH)
            block = spectra[:, a:b]
            for key, factor in factors.items():
                out[key][:, a:b] = g.inverse_at(block * factor[:, None, None], times[key])
        out['w'][0], out['v'][0] = out.pop('w0')[0], out.pop('v0')[0]
        out['w_first'] -= out['w']
        out['v_first'] -= out['v']
        tail_w, tail_v, tail_w_first, tail_v_first = (
            a / self.track.rho for a in self._tails(h, steps))
        return Kernels(out['w'], out['v'], out['w_first'], out['v_first'], tail_w, tail_v,
                       tail_w_first - tail_w, tail_v_first - tail_v)

    def _tails(self, h: float, lags: int):
        """Hat-weighted integrals of I_b (displacement) and I_a (velocity) by lag."""
        nodes, weights = QUADRATURE
        g = self.track.grid
        # on [l h, (l + 1) h] for l = 0..lags: the falling and the rising side of the hats
        a = h * np.arange(lags + 1)
        tau = a[:, None] + 0.5 * h * (nodes + 1.0)[None]                 # (L + 1, q)
        theta = (tau - a[:, None]) / h
        Ia, Ib, _ = g.correction(tau.ravel())
        Ia, Ib = Ia.reshape(tau.shape), Ib.reshape(tau.shape)
        wq = 0.5 * h * weights
        fall = [((1.0 - theta) * f) @ wq for f in (Ib, Ia)]             # hat of lag l, right
        rise = [(theta * f) @ wq for f in (Ib, Ia)]                      # hat of lag l + 1, left
        whole = [f.copy() for f in fall]                        # lag 0: the left half only
        first = [np.zeros_like(f) for f in fall]                # m = 0: the right half only
        for f, r, wh in zip(first, rise, whole):
            wh[1:] += r[:-1]
            f[1:] = r[:-1]
        return whole[0], whole[1], first[0], first[1]
