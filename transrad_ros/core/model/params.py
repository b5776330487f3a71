"""Parameters of a case: SI inputs, Table 1 of the paper as defaults, validation, scaling.

Every field is SI and unscaled. :func:`scaled` is the one place where quantities are divided
by the bending stiffness EI, as the paper's equations (1)-(3) assume.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields, replace
from typing import Any, Mapping

DIRECTIONS = ('soft_to_stiff', 'stiff_to_soft')
DAMPING_MODELS = ('ratio', 'constant')
LOAD_MODELS = ('impulse', 'hat', 'cubic')
METHODS = ('auto', 'sequential', 'superposition', 'stepping')
Q_REFERENCES = ('train', 'axle')
SPEED_UNITS = ('c_min', 'm/s')
# A passage is one frequency grid over its duration, which the train lengthens: its Green's
# functions (Y x M x n, 0.4 GB for one axle at 2000 Hz, dx 0.1 m) grow with it.
TRAIN_DOMAINS_MAX = 4.0
# the band limit f_max where numerics.f_max is 0: the superposition and stepping methods
# are converged in f_max at OWN_F_MAX; the sequential method's restarts lose less the
# higher the band limit, and a finer grid makes more of them (docs/convergence.md), so its
# own is a share of the load's node-passing frequency v / dx, rounded up to F_MAX_STEP and
# never below SEQUENTIAL_F_MIN
OWN_F_MAX = 1000.0                  # [Hz]
SEQUENTIAL_F_MIN = 2000.0           # [Hz]
SEQUENTIAL_PASSING_SHARE = 0.3      # f_max / (v / dx) of the sequential method's own
F_MAX_STEP = 500.0                  # [Hz]
SEQUENTIAL_LOAD = 'cubic'           # the sequential method's own numerics.load


class ParameterError(ValueError):
    """A parameter is outside its allowed range; the message names it."""


def _positive(name: str, value: float) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise ParameterError(f'{name} must be a finite number > 0, got {value!r}')


def _non_negative(name: str, value: float) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
        raise ParameterError(f'{name} must be a finite number >= 0, got {value!r}')


def _choice(name: str, value: str, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise ParameterError(f'{name} must be one of {allowed}, got {value!r}')


@dataclass(frozen=True)
class Beam:
    """Euler-Bernoulli rail: bending stiffness EI [N m^2] and mass per length rho [kg/m]."""

    EI: float = 6.42e6
    rho: float = 268.33

    def validate(self) -> None:
        _positive('beam.EI', self.EI)
        _positive('beam.rho', self.rho)


@dataclass(frozen=True)
class Foundation:
    """Piecewise-linear Winkler foundation of the soft side (Table 1, Sect. 3).

    k_A..k_D are the branch stiffnesses [N/m^2] of the soft side; the stiff side has p times
    these. q = w_el / w^e_max sets the elastic limit, w^e_max the peak steady-state settlement
    on the soft side (Sect. 3) of the whole train (``q_reference='train'``: the paper's
    "steady-state eigenfield in the linear regime", for a train its eigenfield) or of one axle
    of load.F0 (``'axle'``: the limit of a single axle, whatever the train). Damping is either
    a ratio zeta of branch A (Eq. 74) or, with ``damping='constant'``, the soft side's c
    everywhere (Sect. 4.4). c_S [N s/m^2] is the damping left in separation (Eq. 72); the paper
    gives no value. ``plastic=False`` keeps every node on branch A (the linear limit of Sect.
    4.1). ``switch_ratio`` sets the C->D switch force R_CD = switch_ratio k_A u_el (default 1:
    the force at which loading left branch A, an inference from the text, not a quote).
    """

    k_A: float = 83.33e6
    k_B: float = 158.33e6
    k_C: float = 233.33e6
    k_D: float = 83.33e6
    q: float = 1.1
    q_reference: str = 'train'
    zeta: float = 0.05
    damping: str = 'ratio'
    c_S: float = 0.0
    plastic: bool = True
    switch_ratio: float = 1.0

    def validate(self) -> None:
        for name in ('k_A', 'k_B', 'k_C', 'k_D'):
            _positive(f'foundation.{name}', getattr(self, name))
        if not (math.isfinite(self.q) and self.q > 1.0):
            raise ParameterError(f'foundation.q must be a finite number > 1, got {self.q!r}')
        _choice('foundation.q_reference', self.q_reference, Q_REFERENCES)
        if not (math.isfinite(self.zeta) and 0.0 < self.zeta < 1.0):
            raise ParameterError(f'foundation.zeta must lie in (0, 1), got {self.zeta!r}')
        _choice('foundation.damping', self.damping, DAMPING_MODELS)
        _non_negative('foundation.c_S', self.c_S)
        if not isinstance(self.plastic, bool):
            raise ParameterError(f'foundation.plastic must be true or false, got {self.plastic!r}')
        if not (math.isfinite(self.switch_ratio) and 0.0 < self.switch_ratio <= 1.0):
            raise ParameterError(
                f'foundation.switch_ratio must lie in (0, 1], got {self.switch_ratio!r}')


@dataclass(frozen=True)
class Transition:
    """Sine-squared transition (Eq. 73): stiffness ratio p over length l_t centred at x_tc."""

    p: float = 5.0
    l_t: float = 0.1
    x_tc: float = 35.0
    direction: str = 'soft_to_stiff'

    def validate(self) -> None:
        if not (math.isfinite(self.p) and self.p >= 1.0):
            raise ParameterError(f'transition.p must be a finite number >= 1, got {self.p!r}')
        _non_negative('transition.l_t', self.l_t)
        _positive('transition.x_tc', self.x_tc)
        _choice('transition.direction', self.direction, DIRECTIONS)


@dataclass(frozen=True)
class Load:
    """Moving constant load F0 [N]; speed in m/s or as a fraction of the soft c_min."""

    F0: float = 80e3
    speed: float = 0.95
    speed_unit: str = 'c_min'

    def validate(self) -> None:
        _positive('load.F0', self.F0)
        _positive('load.speed', self.speed)
        _choice('load.speed_unit', self.speed_unit, SPEED_UNITS)


@dataclass(frozen=True)
class Train:
    """The axles of the train: offsets [m] behind the leading axle and loads [N].

    ``axle_offsets`` starts at 0 (the leading axle, whose position the result carries and the
    node's odometry gives) and increases strictly; ``axle_loads`` holds one load per axle, or
    none: every axle then carries ``load.F0``. The elastic limit u_el stays a single axle's
    of ``load.F0`` (Sect. 3): it is the foundation's, not the train's.
    """

    axle_offsets: tuple = (0.0,)
    axle_loads: tuple = ()

    def __post_init__(self):
        """Hold any sequence given (a list, a ROS array) as a tuple: the case stays hashable."""
        for name in ('axle_offsets', 'axle_loads'):
            value = getattr(self, name)
            if not isinstance(value, (tuple, str)) and hasattr(value, '__iter__'):
                object.__setattr__(self, name, tuple(value))

    def validate(self) -> None:
        offsets, loads = self.axle_offsets, self.axle_loads
        if not offsets or offsets[0] != 0.0:
            raise ParameterError(
                f'train.axle_offsets must start with 0.0 (the leading axle), got {offsets!r}')
        for d in offsets:
            _non_negative('train.axle_offsets', d)
        if any(b <= a for a, b in zip(offsets, offsets[1:])):
            raise ParameterError(
                f'train.axle_offsets must increase strictly (distances behind the leading '
                f'axle, in order), got {offsets!r}')
        if loads and len(loads) != len(offsets):
            raise ParameterError(
                f'train.axle_loads must hold one load per axle of train.axle_offsets '
                f'({len(offsets)}), or none, got {len(loads)}: {loads!r}')
        for F in loads:
            _positive('train.axle_loads', F)

    def length(self) -> float:
        """Distance from the leading to the last axle [m]."""
        return float(self.axle_offsets[-1])


@dataclass(frozen=True)
class Domain:
    """Computational domain [0, L] with node spacing dx [m].

    dx 0.04 m (with numerics.f_max 1000 Hz) puts A_pl by superposition with the impulses
    within 0.5 % of its converged value at Fig. 8, zeta 0.20 and 1.05 c_min (-0.09, -0.28,
    +0.04 %; docs/convergence.md); dx 0.05 m is 1.5 % off at 1.05 c_min, dx 0.1 m 3.5 % at
    zeta 0.20.
    """

    L: float = 50.0
    dx: float = 0.04

    def validate(self) -> None:
        _positive('domain.L', self.L)
        _positive('domain.dx', self.dx)
        n = self.L / self.dx
        if abs(n - round(n)) > 1e-6 * n:
            raise ParameterError(f'domain.L / domain.dx must be an integer, got {n!r}')
        if round(n) < 16:
            raise ParameterError(f'domain.L / domain.dx must be >= 16 cells, got {round(n)}')


@dataclass(frozen=True)
class Numerics:
    """Frequency grid of the Laplace inversion (Sect. 2.2).

    f_max [Hz] is the maximum frequency of integration; 0 (the default) takes the method's
    own (:meth:`Params.band_limit`). The grid spans a time window of
    ``window`` times the simulated duration (df = 1 / (window * duration) unless df > 0 is
    given), and sigma = ``sigma_window`` / (window * duration) unless sigma > 0 is given:
    the wrap-around of the trapezoidal rule is damped by exp(-sigma_window).
    t_end [s] is the end of the run (0: until the load is ``tail`` metres past x = L).
    ``load`` is how the point load reaches the nodes: 'impulse', one impulse F0/v per node
    as it passes (Eq. 25); 'hat', shared linearly between the two nodes around it, or
    'cubic', among four nodes by Keys' kernel (the same impulse spread; see core/load.py);
    '' (the default) takes the method's own (:meth:`Params.load_model`).
    ``method`` is how the nonlinear track is solved: 'sequential', a new Laplace interval of
    the whole domain at every event (the paper's); 'superposition', the elastic track's
    response plus its Green's functions driven by the yielding nodes' reaction corrections;
    'stepping', the elastic track's response plus a correction field stepped in time on the
    same grid (its cost does not grow with the train); or 'auto' (the default), stepping.
    Both of the last two step at h = dt / ``substeps`` with dt the output step of the
    frequency grid; 0 (the default) takes the method's own (superposition 2, stepping 16).
    """

    f_max: float = 0.0
    df: float = 0.0
    sigma: float = 0.0
    window: float = 4.0
    sigma_window: float = 10.0
    t_end: float = 0.0
    tail: float = 10.0
    load: str = ''
    method: str = 'auto'
    substeps: int = 0

    def validate(self) -> None:
        _non_negative('numerics.f_max', self.f_max)
        _choice('numerics.load', self.load, ('',) + LOAD_MODELS)
        _choice('numerics.method', self.method, METHODS)
        if not (isinstance(self.substeps, int) and not isinstance(self.substeps, bool)
                and 0 <= self.substeps <= 64):
            raise ParameterError(
                f'numerics.substeps must be an integer in [0, 64], got {self.substeps!r}')
        _non_negative('numerics.df', self.df)
        _non_negative('numerics.sigma', self.sigma)
        if not (math.isfinite(self.window) and self.window >= 2.0):
            raise ParameterError(f'numerics.window must be >= 2, got {self.window!r}')
        _positive('numerics.sigma_window', self.sigma_window)
        _non_negative('numerics.t_end', self.t_end)
        _non_negative('numerics.tail', self.tail)


@dataclass(frozen=True)
class Params:
    """One case: beam, foundation, transition, load, train, domain and numerics."""

    beam: Beam = field(default_factory=Beam)
    foundation: Foundation = field(default_factory=Foundation)
    transition: Transition = field(default_factory=Transition)
    load: Load = field(default_factory=Load)
    train: Train = field(default_factory=Train)
    domain: Domain = field(default_factory=Domain)
    numerics: Numerics = field(default_factory=Numerics)

    def validate(self) -> 'Params':
        for part in (self.beam, self.foundation, self.transition, self.load, self.train,
                     self.domain, self.numerics):
            part.validate()
        if self.train.length() > TRAIN_DOMAINS_MAX * self.domain.L:
            raise ParameterError(
                f'train.axle_offsets: a train of {self.train.length():g} m is longer than '
                f'{TRAIN_DOMAINS_MAX:g} domains (domain.L = {self.domain.L:g} m): the passage '
                'is solved in one frequency grid whose size grows with the train')
        if self.transition.x_tc >= self.domain.L:
            raise ParameterError(
                f'transition.x_tc must lie inside (0, domain.L={self.domain.L}), '
                f'got {self.transition.x_tc!r}')
        return self

    # --- derived quantities ------------------------------------------------------------
    def soft_c_min(self) -> float:
        """Minimum phase velocity of the soft side, (4 k_A EI / rho^2)^(1/4) [m/s]."""
        return (4.0 * self.foundation.k_A * self.beam.EI / self.beam.rho ** 2) ** 0.25

    def velocity(self) -> float:
        """Load velocity [m/s]."""
        if self.load.speed_unit == 'm/s':
            return float(self.load.speed)
        return float(self.load.speed) * self.soft_c_min()

    def duration(self) -> float:
        """Return the simulated time [s]: t_end, or until the last axle is ``tail`` m past L."""
        if self.numerics.t_end > 0:
            return self.numerics.t_end
        return self.exit_position() / self.velocity()

    def exit_position(self) -> float:
        """Return where the leading axle is [m] when the last one is ``tail`` m past L."""
        return self.domain.L + self.train.length() + self.numerics.tail

    def axle_loads(self) -> tuple[float, ...]:
        """Each axle's load [N]: ``train.axle_loads``, or ``load.F0`` for every axle."""
        return self.train.axle_loads or (self.load.F0,) * len(self.train.axle_offsets)

    def band_limit(self) -> float:
        """Return f_max [Hz]: ``numerics.f_max``, or where that is 0 the method's own.

        The method's own is OWN_F_MAX, and for ``numerics.method`` 'sequential'
        SEQUENTIAL_PASSING_SHARE of the node-passing frequency v / dx rounded up to a
        multiple of F_MAX_STEP, or SEQUENTIAL_F_MIN where that is higher.
        """
        if self.numerics.f_max > 0.0:
            return float(self.numerics.f_max)
        if self.numerics.method != 'sequential':
            return OWN_F_MAX
        passing = self.velocity() / self.domain.dx
        return max(SEQUENTIAL_F_MIN, F_MAX_STEP * math.ceil(
            SEQUENTIAL_PASSING_SHARE * passing / F_MAX_STEP - 1e-9))

    def load_model(self) -> str:
        """Return how the load reaches the nodes: ``numerics.load``, or where '' the method's own.

        The method's own is 'impulse', and SEQUENTIAL_LOAD for ``numerics.method``
        'sequential': its restarts cut through the band-limited response to the nodal
        impulses, whose steps then enter the w0_ddot a restart hands on, and its A_pl
        overshoots as f_max grows; with the kernel it converges from below
        (docs/convergence.md).
        """
        if self.numerics.load:
            return self.numerics.load
        return SEQUENTIAL_LOAD if self.numerics.method == 'sequential' else 'impulse'

    def nodes(self) -> int:
        return int(round(self.domain.L / self.domain.dx)) + 1


# --- flat name=value access (CLI overrides, ROS parameters) ------------------------------
def to_flat(params: Params) -> dict[str, Any]:
    """``{'beam.EI': 6.42e6, ...}``: the dotted names used by YAML, --set and ROS.

    A list parameter (``train.axle_offsets``) comes as a list, as YAML and JSON hold it.
    """
    flat = {}
    for group in fields(params):
        part = getattr(params, group.name)
        for f in fields(part):
            value = getattr(part, f.name)
            flat[f'{group.name}.{f.name}'] = list(value) if isinstance(value, tuple) else value
    return flat


def _coerce(name: str, value: Any, like: Any) -> Any:
    if isinstance(like, list):          # a list of numbers (a ROS DOUBLE_ARRAY)
        if isinstance(value, (str, bytes, Mapping)) or not hasattr(value, '__iter__'):
            raise ParameterError(f'{name} must be a list of numbers, got {value!r}')
        return tuple(_coerce(name, item, 0.0) for item in value)
    if isinstance(like, bool):
        if isinstance(value, str) and value.lower() in ('true', 'false'):
            return value.lower() == 'true'
        if isinstance(value, bool):
            return value
        raise ParameterError(f'{name} must be true or false, got {value!r}')
    if isinstance(like, int):
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise ParameterError(f'{name} must be an integer, got {value!r}') from None
        if not number.is_integer():
            raise ParameterError(f'{name} must be an integer, got {value!r}')
        return int(number)
    if isinstance(like, float):
        try:
            return float(value)
        except (TypeError, ValueError):
            raise ParameterError(f'{name} must be a number, got {value!r}') from None
    return str(value)


def from_flat(values: Mapping[str, Any], base: Params | None = None) -> Params:
    """Build validated :class:`Params` from dotted names, refusing unknown names."""
    base = base or Params()
    groups = {g.name: dataclasses.asdict(getattr(base, g.name)) for g in fields(base)}
    known = to_flat(base)
    for name, value in values.items():
        if name not in known:
            raise ParameterError(f'unknown parameter {name!r}; known: {sorted(known)}')
        group, key = name.split('.', 1)
        groups[group][key] = _coerce(name, value, known[name])
    parts = {g.name: type(getattr(base, g.name))(**groups[g.name]) for g in fields(base)}
    return Params(**parts).validate()


def from_nested(tree: Mapping[str, Any], base: Params | None = None) -> Params:
    """Build :class:`Params` from ``{'beam': {'EI': ...}, ...}`` (YAML form)."""
    flat = {}
    for group, sub in tree.items():
        if not isinstance(sub, Mapping):
            raise ParameterError(f'parameter group {group!r} must be a mapping, got {sub!r}')
        for key, value in sub.items():
            flat[f'{group}.{key}'] = value
    return from_flat(flat, base)


def with_overrides(params: Params, **groups: Mapping[str, Any]) -> Params:
    """Return a copy with some fields replaced, e.g. ``load={'speed': 1.0}``."""
    parts = {name: replace(getattr(params, name), **vals) for name, vals in groups.items()}
    return replace(params, **parts).validate()


# --- scaling by EI: the one place ---------------------------------------------------------
@dataclass(frozen=True)
class Scaled:
    """Quantities divided by EI, as in Eqs. (1)-(3): rho, F0 and the soft-side stiffnesses."""

    rho: float
    F0: float
    k_soft: dict
    c_soft: float
    c_S: float
    v: float


def scaled(params: Params) -> Scaled:
    EI = params.beam.EI
    fnd = params.foundation
    k_soft = {h: getattr(fnd, f'k_{h}') / EI for h in 'ABCD'}
    rho = params.beam.rho / EI
    c_soft = 2.0 * fnd.zeta * math.sqrt(rho * k_soft['A'])
    return Scaled(rho=rho, F0=params.load.F0 / EI, k_soft=k_soft, c_soft=c_soft,
                  c_S=fnd.c_S / EI, v=params.velocity())
