"""What each parameter of a case means: unit, description and allowed values, by flat name.

One table for every reader of the case: the ROS nodes' ParameterDescriptors (``ros2 param
describe``) and documentation. The constraints restate what ``Params.validate`` enforces.
"""
from dataclasses import dataclass


@dataclass(frozen=True)
class Spec:
    """A parameter's unit ('' if none), one-line description and allowed values."""

    unit: str
    description: str
    constraint: str


#: Flat name (``group.field``, as in :func:`transrad_ros.core.model.params.to_flat`) -> Spec.
PARAMETERS = {
    'beam.EI': Spec('N m^2', 'bending stiffness of the rail', 'finite, > 0'),
    'beam.rho': Spec('kg/m', 'mass per length of the rail', 'finite, > 0'),
    'foundation.k_A': Spec('N/m^2', 'branch A (loading) stiffness of the soft side',
                           'finite, > 0'),
    'foundation.k_B': Spec('N/m^2', 'branch B (plastic loading) stiffness, soft side',
                           'finite, > 0'),
    'foundation.k_C': Spec('N/m^2', 'branch C (unloading) stiffness, soft side', 'finite, > 0'),
    'foundation.k_D': Spec('N/m^2', 'branch D (reloading) stiffness, soft side', 'finite, > 0'),
    'foundation.q': Spec('', 'elastic limit over the soft side\'s peak steady settlement',
                         'finite, > 1'),
    'foundation.q_reference': Spec('', 'whose peak steady settlement foundation.q scales',
                                   "'train' or 'axle'"),
    'foundation.zeta': Spec('', 'damping ratio of branch A (damping = ratio)', 'in (0, 1)'),
    'foundation.damping': Spec('', 'damping model', "'ratio' or 'constant'"),
    'foundation.c_S': Spec('N s/m^2', 'damping left in separation', 'finite, >= 0'),
    'foundation.plastic': Spec('', 'elasto-plastic foundation; false keeps every node on A',
                               'true or false'),
    'foundation.switch_ratio': Spec('', 'C->D switch force over k_A u_el', 'in (0, 1]'),
    'transition.p': Spec('', 'stiffness ratio of the stiff side to the soft side',
                         'finite, >= 1'),
    'transition.l_t': Spec('m', 'length of the sine-squared transition', 'finite, >= 0'),
    'transition.x_tc': Spec('m', 'centre of the transition', 'in (0, domain.L)'),
    'transition.direction': Spec('', 'which side the load comes from',
                                 "'soft_to_stiff' or 'stiff_to_soft'"),
    'load.F0': Spec('N', 'moving constant load', 'finite, > 0'),
    'load.speed': Spec('m/s or c_min', 'load speed, in load.speed_unit', 'finite, > 0'),
    'load.speed_unit': Spec('', 'unit of load.speed: m/s or the soft side\'s c_min',
                            "'c_min' or 'm/s'"),
    'train.axle_offsets': Spec('m', 'distance of each axle behind the leading axle',
                               'finite, starts at 0, strictly increasing, the last '
                               '<= 4 domain.L'),
    'train.axle_loads': Spec('N', 'load of each axle; empty: every axle at load.F0',
                             'finite, > 0, one per axle, or empty'),
    'domain.L': Spec('m', 'length of the computational domain [0, L]', 'finite, > 0'),
    'domain.dx': Spec('m', 'node spacing', 'finite, > 0; L / dx an integer >= 16'),
    'numerics.f_max': Spec('Hz', "maximum frequency of the Laplace inversion; 0: the "
                           "method's own", 'finite, >= 0'),
    'numerics.df': Spec('Hz', 'frequency step; 0: 1 / (window * duration)', 'finite, >= 0'),
    'numerics.sigma': Spec('1/s', 'damping of the inversion contour; 0: from sigma_window',
                           'finite, >= 0'),
    'numerics.window': Spec('', 'time window of the frequency grid over the duration',
                            'finite, >= 2'),
    'numerics.sigma_window': Spec('', 'wrap-around damping exponent', 'finite, > 0'),
    'numerics.t_end': Spec('s', 'end of a run; 0: until the load is tail past L',
                           'finite, >= 0'),
    'numerics.tail': Spec('m', 'distance past x = L at which a passage ends', 'finite, >= 0'),
    'numerics.load': Spec('', "how the point load reaches the nodes; '': the method's own",
                          "'', 'impulse', 'hat' or 'cubic'"),
    'numerics.method': Spec('', 'solver of the nonlinear track',
                            "'auto', 'sequential', 'superposition' or 'stepping'"),
    'numerics.substeps': Spec('', "steps per output step dt; 0: the method's own",
                              'an integer in [0, 64]'),
}


@dataclass(frozen=True)
class Setting(Spec):
    """A node's own parameter: a Spec and its default value, whose type is enforced."""

    default: object
