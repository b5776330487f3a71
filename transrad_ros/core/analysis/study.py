"""Parametric studies of Sects. 4.3-4.5: one run's results, a resumable cache, a design query.

A sweep is a list of flat override dicts (``{'transition.l_t': 2.0, 'load.speed': 0.95}``).
:func:`run_one` turns one full set of overrides into the scalars the paper plots: the plastic
deformation area A_pl (Sect. 4.3), the radiated free-field energy (Fig. 13) and, if asked, its
spectra (Fig. 14), the maximum power input normalised by the soft side's steady state
(Fig. 16) and the energy input difference against the linear system (Eq. 78, Fig. 15), for
the first and, if asked, the second passage (Fig. 17). :class:`Cache` stores each run under a
hash of its full flat parameters, its options and the core's source (:data:`CODE_VERSION`),
so an interrupted sweep resumes and a changed solver does not serve old results.
:func:`shortest_transition` answers the design question of the paper's conclusion: the
shortest l_t whose A_pl stays within a bound. Pure numpy/scipy; parallel execution is the
caller's (``transrad-study`` uses Dask).
"""
from __future__ import annotations

import functools
import gc
import hashlib
import json
import math
import os
import time
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np

from .energy import (free_field_flux, section_nodes, spectral_energy_density, spectral_integral,
                     train_power)
from ..model.params import Params, from_flat, to_flat, with_overrides
from ..solvers.contract import Frames
from ..solvers.factory import NumericalInstability, PlasticAtBoundary, make_solver
from ..solvers.kept import Kept
from ..solvers.sequential import Simulation
from . import crosscheck
from ..linear.laplace import FrequencyGrid
from ..linear.track import check_resolution, Track

# A_pl by superposition with the impulses within 0.5 % of its converged value at Fig. 8,
# zeta 0.20 and 1.05 c_min (-0.09, -0.28, +0.04 %; docs/convergence.md): dx 0.1 m is 3.5 % off
# at zeta 0.20, dx 0.05 m 1.5 % at 1.05 c_min; f_max moves A_pl by 0.07 % at most from 1000 to
# 4000 Hz. The passing check (Track.check_speed) then admits speeds down to about 0.16 c_min.
STUDY_DEFAULTS = {'domain.dx': 0.04, 'numerics.f_max': 0.0}     # the method's own: 1000 Hz
SCHEMA = 6          # bump when run_one's definitions change: old cache entries then miss
EIGENFIELD_BLOCK = 256  # times the eigenfield's direct inversion sums at once (memory)
SECTION = 10.0      # [m] cross-sections of the radiated energy, either side of x_tc (Sect. 4.4)


def code_version(package: str | os.PathLike = Path(__file__).parents[1]) -> str:
    """SHA-256 of the paths and source text of the modules in ``package`` (the core)."""
    digest = hashlib.sha256()
    for path in sorted(Path(package).rglob('*.py')):
        name = path.relative_to(package).as_posix()
        digest.update(name.encode() + b'\0' + path.read_bytes() + b'\0')
    return digest.hexdigest()


CODE_VERSION = code_version()   # once, at import: the solver a cached result was computed by


def case(overrides: Mapping[str, Any]) -> Params:
    """Validate :class:`Params`: Table 1, then :data:`STUDY_DEFAULTS`, then ``overrides``."""
    return from_flat({**STUDY_DEFAULTS, **overrides})


def cache_key(params: Params, passages: int = 1, spectra: bool = False,
              study: str = 'run_one') -> str:
    """SHA-256 of the flat parameters, the options of :func:`run`, SCHEMA and CODE_VERSION."""
    text = json.dumps({'params': to_flat(params), 'passages': passages, 'spectra': spectra,
                       'study': study, 'schema': SCHEMA, 'code': CODE_VERSION},
                      sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def soft_power(tr: Track) -> float:
    """Steady-state power input on the soft side of a track [W] (Fig. 16).

    P_soft = sum_j F_j v w'(x_j) over the axles, w the train's steady state there; one
    axle: F0 v w^e'(0).
    """
    soft = 0 if tr.params.transition.direction == 'soft_to_stiff' else 1
    slope = tr.train_field(tr.eigen[soft])(-tr.offsets, 1)
    return float(tr.v * np.dot(tr.params.axle_loads(), slope))


def _power(params: Params, track: Track, res: Frames,
           spectra: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict]:
    """Return times [s], power input P^in [W] in all and per axle, and the radiation.

    ``res`` are a run's frames over ``track``. The power is :func:`~.energy.train_power`'s:
    NaN where no axle (or that axle) is inside.
    """
    return (res.t, *train_power(params, track.x, res.w_dot, res.x_load),
            _radiated(params, track, res, spectra))


def homogeneous(params: Params, side: int, grid=None) -> Params:
    """Return the linear homogeneous track of the medium on ``side`` (0 left, 1 right).

    Its foundation is that side's end of the profile everywhere (branch stiffnesses p times
    the soft ones on the stiff side, the same damping c as there), the load runs on the
    same trajectory (its speed in m/s) and, with ``grid`` (a
    :class:`~.laplace.FrequencyGrid`), the frequency grid is that one, so that the run's
    frames fall on the case's times. Its run is the eigenfield of that medium on the case's
    grid (Eq. 34 as the discrete model has it), the w^e of :func:`~.energy.free_field_flux`.
    """
    fnd, tr = params.foundation, params.transition
    stiff = (side == 1) == (tr.direction == 'soft_to_stiff')
    factor = tr.p if stiff else 1.0
    zeta = fnd.zeta / math.sqrt(factor) if fnd.damping == 'constant' else fnd.zeta
    numerics = {} if grid is None else {'df': grid.domega / (2 * math.pi), 'sigma': grid.sigma}
    return with_overrides(
        params, transition={'p': 1.0},
        foundation={**{f'k_{h}': factor * getattr(fnd, f'k_{h}') for h in 'ABCD'},
                    'zeta': zeta, 'plastic': False},
        load={'speed': params.velocity(), 'speed_unit': 'm/s'}, numerics=numerics)


def radiation_start(track) -> float:
    """Leading axle's position [m] from which the radiated energy is integrated (Eq. 77).

    The free field of the transition begins as the eigenfield's front ahead of the load
    reaches the zone: with the load Track.lead before it (5 decay lengths of the front), the
    energy that has crossed either section is 2e-8 of E^f (the benchmark, tests/
    test_energy.py). What crossed them before is the transient the load's entry into the
    domain launched (its discrete near field does not match the continuous one of the
    entry side), 0.023 J at the right section of Fig. 14's case, 12 % of the linear
    E^f_right: a wave of 1-2 kHz, faster than the load, that has passed by then.
    """
    tr = track.params.transition
    return tr.x_tc - 0.5 * tr.l_t - track.lead(track.eigen[0])


def grid_eigenfield(params: Params, grid: FrequencyGrid, t: np.ndarray,
                    nodes: slice) -> tuple[np.ndarray, np.ndarray]:
    """Return w, w_dot (time, node) of the run of ``params`` at times t [s] and ``nodes``.

    ``params`` is a homogeneous track on the case's frequency grid ``grid`` (refused on
    another: see :func:`homogeneous`): its run is the eigenfield w^e of Eq. (76) as the grid
    carries it, not the analytic one. Only the nodes asked for are inverted, by the direct
    sum of the trapezoidal rule (the run's FFT gives the same to round-off, 3e-14 of the
    peak, over every node). The arrays are read-only: the passages of a case, which ask for
    the same times, share them; the homogeneous track is not kept.
    """
    t = np.ascontiguousarray(t, dtype=float)
    return _eigenfield_at(params, (grid.n, grid.domega, grid.sigma), t.tobytes(),
                          nodes.start, nodes.stop)


@functools.lru_cache(maxsize=4)   # both sections' for a case's passages and its linear run
def _eigenfield_at(params: Params, grid: tuple, times: bytes, start: int, stop: int):
    sim = Simulation(params)        # linear, one speed: one interval holds the whole run
    g = sim.track.grid
    if (g.n, g.domega, g.sigma) != grid:
        raise ValueError('the homogeneous track\'s frequency grid is not the case\'s: give it '
                         'the case\'s (homogeneous(..., grid))')
    t, nodes = np.frombuffer(times), slice(start, stop)
    parts = [sim.interval.state_at(sim.track, t[i:i + EIGENFIELD_BLOCK], nodes)
             for i in range(0, max(len(t), 1), EIGENFIELD_BLOCK)]
    w, w_dot = (np.concatenate([part[i] for part in parts]) for i in (0, 1))
    w.flags.writeable = w_dot.flags.writeable = False
    return w, w_dot


def _radiated(params: Params, track: Track, res: Frames, spectra: bool) -> dict:
    """Free-field energy [J] through the cross-sections SECTION m left and right of x_tc.

    ``E_left`` is the energy running left (-x) at the left section, ``E_right`` the energy
    running right at the right one: Eq. (76) against each medium's eigenfield on the same
    grid (:func:`homogeneous`), integrated from the frames where the leading axle is past
    :func:`radiation_start` to the run's end (Eq. 77; Fig. 13). With ``spectra`` also their
    spectral densities (Eq. 77; Fig. 14) per hertz, ``Es_left`` and ``Es_right`` [J/Hz] at
    the frequencies k ``Es_df`` [Hz], k = 0, 1, ..., up to the Nyquist frequency of that
    window, and their integrals over frequency ``Es_int_left``, ``Es_int_right`` [J], equal
    to ``E_left``, ``E_right``.
    """
    x_tc, dt = params.transition.x_tc, res.t[1] - res.t[0]
    window = res.x_load >= radiation_start(track)
    t = res.t[window]
    out = {}
    for name, x_c, side, sign in (('left', x_tc - SECTION, 0, -1.0),
                                  ('right', x_tc + SECTION, 1, 1.0)):
        at = section_nodes(track.x, x_c)        # the section's stencil, not the whole field
        w_e, w_dot_e = grid_eigenfield(homogeneous(params, side, track.grid), track.grid, t,
                                       at)
        S, parts = free_field_flux(track.x[at], res.w[window, at], res.w_dot[window, at],
                                   w_e, w_dot_e, x_c)
        scale = sign * params.beam.EI
        out[f'E_{name}'] = float(scale * S.sum() * dt)
        if spectra:
            omega, E_s = spectral_energy_density(t, parts)
            out[f'Es_{name}'] = (2 * np.pi * scale * E_s).tolist()     # per Hz
            out[f'Es_int_{name}'] = scale * spectral_integral(omega, E_s, len(t))
    if spectra:
        out['Es_df'] = 1.0 / (len(t) * dt)
    return out


def _energy(t, P) -> np.ndarray:
    """Energy input [J]: the time integral of P^in (..., and per axle in the last axis)."""
    return np.trapezoid(np.nan_to_num(P), t, axis=0)


def _passage(params: Params, sim, t, P_lin, P_soft, spectra: bool) -> dict:
    """Results of one passage (a solver, run here) against the linear run's power P_lin.

    A passage by the sequential method also gets the stepping solver's A_pl over the same
    track from the same foundation (``A_pl_stepping``, crosscheck.reference) and the
    relative difference from it (``A_pl_apart``): the sequential run's error, estimated.
    """
    checked = {}
    if crosscheck.applies(params):
        ref = crosscheck.reference(params, sim.track, foundation=sim.foundation)
        checked = {'A_pl_stepping': float(np.trapezoid(ref.w_pl, ref.track.x))}
    _, P, P_axles, radiated = _power(params, sim.track, sim.run(), spectra)
    A_pl = float(np.trapezoid(sim.w_pl, sim.track.x))
    if checked:
        checked['A_pl_apart'] = crosscheck.relative_error(A_pl, checked['A_pl_stepping'])
    return {**radiated, 'A_pl': A_pl, **checked,
            'w_pl_min': float(sim.w_pl.min()),
            'events': len(sim.events),
            'P_max_norm': float(np.nanmax(P) / P_soft),
            'E_in': float(_energy(t, P)), 'E_in_axles': _energy(t, P_axles).tolist(),
            'dE_in': float(_energy(t, P - P_lin))}       # Eq. (78)


def _reference(overrides: Mapping[str, Any], spectra: bool):
    """Return the case, the Kept of its passages, P_soft and the linear run's :func:`_power`.

    The linear run is the elastic run that the passages share (:meth:`~.kept.Kept.elastic`,
    the sequential method's linear interval): solved once, for it and for them.
    """
    params = case(overrides)
    kept = Kept(Track(params))
    elastic = kept.elastic(params)
    n, s = elastic.samples_until(math.inf), elastic.samples     # the whole passage
    linear = Frames(s.t[:n], s.w[:n], s.w_dot[:n], s.x_load[:n])
    return params, kept, soft_power(kept.track), _power(params, kept.track, linear, spectra)


def run_one(overrides: Mapping[str, Any], passages: int = 1, spectra: bool = False) -> dict:
    """Run a case and its linear counterpart; return the study's results.

    Parameters
    ----------
    overrides : mapping
        Flat parameter overrides on top of :data:`STUDY_DEFAULTS` (see :func:`case`).
    passages : {1, 2}
        With 2, a second load passes over the foundation the first one left (Fig. 17).
    spectra : bool
        Also return the spectra of the radiated energy (Fig. 14; see :func:`_radiated`).

    Returns
    -------
    dict
        ``A_pl`` [m^2] (<= 0), ``w_pl_min`` [m], ``events``, ``P_max_norm`` (max of P^in over
        the run divided by ``P_soft`` [W]), ``P_lin_max_norm`` (the same for the linear
        system), ``E_in`` [J] (the integral of P^in over the run: the train's work, summed
        over its axles), ``E_in_axles`` [J] (the same per axle, leading axle first; both
        ``_lin`` for the linear system too), ``dE_in`` [J] (Eq. 78: the integral of
        P^in - P^in_lin over the run),
        ``E_left``, ``E_right`` [J] (radiated free-field energy, Fig. 13; ``_lin`` for the
        linear system) and with ``spectra`` their spectra (``Es_left``, ``Es_right``,
        ``Es_df``, ``Es_int_left``, ``Es_int_right`` and the same with ``_lin``), with
        suffix ``_2`` the same for the second passage (A_pl then totals both), ``status``
        (``'ok'``, or ``'plastic_at_boundary'`` with NaN scalars: the domain is too short)
        and ``wall_s`` [s].
    """
    if passages not in (1, 2):
        raise ValueError(f'passages must be 1 or 2, got {passages!r}')
    t0 = time.perf_counter()
    params, kept, P_soft, linear = _reference(overrides, spectra)
    t, P_lin, P_lin_axles, radiated_lin = linear
    out = {'P_soft': P_soft, 'P_lin_max_norm': float(np.nanmax(P_lin) / P_soft),
           'E_in_lin': float(_energy(t, P_lin)),
           'E_in_axles_lin': _energy(t, P_lin_axles).tolist(),
           **{f'{k}_lin': v for k, v in radiated_lin.items()}}
    names = ('A_pl', 'w_pl_min', 'events', 'P_max_norm', 'E_in', 'dE_in', 'E_left', 'E_right')
    try:
        first = make_solver(params, track=kept.track, kept=kept)
        out.update(_passage(params, first, t, P_lin, P_soft, spectra))
        if passages == 2:
            second = make_solver(params, track=kept.track, foundation=first.foundation,
                                 kept=kept)
            out.update({f'{k}_2': v for k, v in
                        _passage(params, second, t, P_lin, P_soft, spectra).items()})
        out['status'] = 'ok'
    except (PlasticAtBoundary, NumericalInstability) as refused:
        suffixes = ('', '_2') if passages == 2 else ('',)
        out.update({f'{k}{s}': math.nan for k in names for s in suffixes})
        out.update({f'E_in_axles{s}': [math.nan] * len(P_lin_axles[0]) for s in suffixes})
        out['status'] = ('plastic_at_boundary' if isinstance(refused, PlasticAtBoundary)
                         else 'numerically_unstable')
    out['wall_s'] = time.perf_counter() - t0
    return out


SHAKEDOWN_TOL = 0.01       # growth of A_pl in a passage, over A_pl, below which it has shaken down


def shakedown(A_pl: Sequence[float], tol: float = SHAKEDOWN_TOL) -> dict:
    """Say whether the settlement A_pl(n) after each passage n has shaken down, and how fast.

    Returns ``shakedown`` (True when the last passage added less than ``tol`` of the
    accumulated |A_pl|; None with fewer than two passages), ``growth_last`` (that share)
    and ``rate_last`` [m^2 per passage] (the last passage's increment of A_pl, <= 0).
    """
    a = np.asarray(A_pl, dtype=float)
    if a.size < 2 or not np.all(np.isfinite(a)):
        return {'shakedown': None, 'growth_last': math.nan, 'rate_last': math.nan}
    rate = float(a[-1] - a[-2])
    growth = abs(rate) / abs(a[-1]) if a[-1] != 0 else 0.0
    return {'shakedown': bool(growth < tol), 'growth_last': float(growth), 'rate_last': rate}


def run_settlement(overrides: Mapping[str, Any], passages: int = 100) -> dict:
    """Run ``passages`` trains one after another, each over the foundation the last one left.

    Parameters
    ----------
    overrides : mapping
        Flat parameter overrides on top of :data:`STUDY_DEFAULTS` (see :func:`case`).
    passages : int
        Number of trains, >= 1.

    Returns
    -------
    dict
        ``rows``: per passage n = 1.. the results of :func:`run_one` for one passage
        (``A_pl`` the settlement accumulated up to it, ``w_pl_min``, ``events``,
        ``P_max_norm``, ``E_in``, ``E_in_axles``, ``dE_in``, ``E_left``, ``E_right``) and
        ``zone_from``, ``zone_to`` [m] (the yielded nodes' extent, NaN if none) and
        ``wall_s`` [s] (the passage's own time, its set-up included); then
        :func:`shakedown` of the A_pl column, ``P_soft`` [W], ``status`` (``'ok'``, or
        ``'plastic_at_boundary'`` with the rows up to the passage that yielded there) and
        ``wall_s`` [s]. Passage 2's row is run_one's ``_2`` results (Fig. 17).
    """
    if not (isinstance(passages, int) and passages >= 1):
        raise ValueError(f'passages must be an integer >= 1, got {passages!r}')
    t0 = time.perf_counter()
    params, kept, P_soft, (t, P_lin, _, _) = _reference(overrides, False)
    rows, foundation, status = [], None, 'ok'
    try:
        for n in range(passages):
            start = time.perf_counter()
            sim = make_solver(params, track=kept.track, foundation=foundation, kept=kept)
            row = _passage(params, sim, t, P_lin, P_soft, False)
            yielded = sim.track.x[sim.w_pl < 0]
            rows.append({'passage': n + 1, **row,
                         'zone_from': float(yielded.min()) if yielded.size else math.nan,
                         'zone_to': float(yielded.max()) if yielded.size else math.nan,
                         'wall_s': time.perf_counter() - start})
            foundation, sim = sim.foundation, None
            gc.collect()    # the zone (a cycle through its solver) freed before the next one
    except PlasticAtBoundary:
        status = 'plastic_at_boundary'
    return {'rows': rows, **shakedown([r['A_pl'] for r in rows]), 'P_soft': P_soft,
            'status': status, 'wall_s': time.perf_counter() - t0}


def run(point: Mapping[str, Any], study: str = 'run_one', **options) -> dict:
    """Compute one point of a sweep: :func:`run_one`, or :func:`run_settlement`.

    ``study`` names which (``'run_one'`` or ``'settlement'``); this is the entry point of
    :func:`serial` and of the Dask workers.
    """
    return {'run_one': run_one, 'settlement': run_settlement}[study](point, **options)


class Cache:
    """One JSON file per run, ``DIR/<cache_key>.json``, holding the parameters and result."""

    def __init__(self, directory: str | os.PathLike):
        self.dir = Path(directory)
        self.dir.mkdir(parents=True, exist_ok=True)

    def _path(self, key: str) -> Path:
        return self.dir / f'{key}.json'

    def get(self, key: str) -> dict | None:
        """Return the stored result, or None (also for a file cut short by an interruption)."""
        try:
            return json.loads(self._path(key).read_text())['result']
        except (OSError, ValueError, KeyError):
            return None

    def put(self, key: str, params: Params, result: Mapping[str, Any]) -> None:
        """Store a result atomically (written aside, then renamed)."""
        tmp = self._path(key).with_suffix('.tmp')
        tmp.write_text(json.dumps({'params': to_flat(params), 'result': dict(result)},
                                  indent=1))
        tmp.replace(self._path(key))


Compute = Callable[..., Iterable[tuple[int, dict]]]


def serial(points: Sequence[Mapping[str, Any]], **options) -> Iterable[tuple[int, dict]]:
    """Compute in this process: (index, ``run(point, **options)``) in order."""
    for i, point in enumerate(points):
        yield i, run(point, **options)


def run_sweep(points: Sequence[Mapping[str, Any]], cache: Cache | None = None,
              compute: Compute = serial, **options) -> tuple[list[dict], int]:
    """Results of a sweep, from the cache where present, else from ``compute``.

    Parameters
    ----------
    points : sequence of mapping
        Full overrides of each run (see :func:`case`).
    cache : Cache, optional
        Each computed result is stored as soon as it arrives, so an interrupted sweep resumes.
    compute : callable
        ``compute(missing_points, **options)`` yields ``(index into missing_points, result)``
        in any order; :func:`serial` by default, a Dask client's in ``transrad-study``.
    **options
        :func:`run`'s keyword options (``study``, ``passages``, ``spectra``), part of the
        cache key.

    Returns
    -------
    (list of dict, int)
        The results in the order of ``points``, and how many runs were computed.

    Raises
    ------
    ParameterError
        Where a point's grid or band is refused (``track.check_resolution``).
    """
    keys = [cache_key(case(p), **options) for p in points]
    results: list[dict | None] = [cache.get(k) if cache else None for k in keys]
    missing = [i for i, r in enumerate(results) if r is None]
    for i in missing:                   # refused here, in one message, not in a worker
        check_resolution(case(points[i]))
    for j, result in compute([points[i] for i in missing], **options):
        i = missing[j]
        results[i] = result
        if cache:
            cache.put(keys[i], case(points[i]), result)
    return results, len(missing)


def grid(**axes: Sequence[Any]) -> list[dict]:
    """Return the Cartesian product of named axes, e.g. ``{'transition.l_t': [0, 1]}``."""
    points = [{}]
    for name, values in axes.items():
        points = [{**p, name: v} for p in points for v in values]
    return points


def shortest_transition(bound: float, evaluate: Callable[[Sequence[float]], Sequence[float]],
                        l_t_scan: Sequence[float], tol: float = 0.05) -> dict:
    """Shortest transition length l_t whose |A_pl| stays within ``bound``.

    A_pl falls only quasi-monotonically with l_t (Sect. 4.3), so the whole scan is evaluated
    first (in parallel where ``evaluate`` allows); the answer lies after the last scanned
    l_t that exceeds the bound, and is refined by bisection between it and the next one.

    Parameters
    ----------
    bound : float
        Largest acceptable plastic deformation area |A_pl| [m^2].
    evaluate : callable
        ``evaluate([l_t, ...])`` returns A_pl [m^2] for each l_t (e.g. via :func:`run_one`).
    l_t_scan : sequence of float
        Increasing transition lengths [m] to scan; the answer is sought within their range.
    tol : float
        Width [m] of the final bracket.

    Returns
    -------
    dict
        ``l_t`` [m]: the shortest length found (None if even the longest scanned one exceeds
        the bound), ``bracket`` (the last length above the bound, ``l_t``) and ``evaluated``:
        all (l_t, A_pl) pairs, in the order computed.
    """
    scan = [float(v) for v in l_t_scan]
    if any(b <= a for a, b in zip(scan, scan[1:])):
        raise ValueError(f'l_t_scan must increase, got {scan}')
    evaluated = list(zip(scan, map(float, evaluate(scan))))
    above = [i for i, (_, a) in enumerate(evaluated) if not abs(a) <= bound]   # NaN: above
    if not above:
        return {'l_t': scan[0], 'bracket': (None, scan[0]), 'evaluated': evaluated}
    if above[-1] == len(scan) - 1:
        return {'l_t': None, 'bracket': (scan[-1], None), 'evaluated': evaluated}
    lo, hi = scan[above[-1]], scan[above[-1] + 1]
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        a = float(evaluate([mid])[0])
        evaluated.append((mid, a))
        if abs(a) <= bound:
            hi = mid
        else:
            lo = mid
    return {'l_t': hi, 'bracket': (lo, hi), 'evaluated': evaluated}
