# Fig. 8 of the paper (config/soft_to_stiff.yaml) under a two-axle bogie.
#   axles:       2.5 m apart (wheelbase of the bogie), each at load.F0 = 80 kN on this rail
#   offsets:     0.0, 2.5 m behind the leading axle
beam: {EI: 6.42e6, rho: 268.33}
foundation: {k_A: 83.33e6, k_B: 158.33e6, k_C: 233.33e6, k_D: 83.33e6, q: 1.1, zeta: 0.05}
transition: {p: 5.0, l_t: 0.1, x_tc: 35.0, direction: soft_to_stiff}
load: {F0: 80.0e3, speed: 0.95, speed_unit: c_min}
train: {axle_offsets: [0.0, 2.5]}
# config/soft_to_stiff.yaml's resolution, A_pl within 0.5 % for a single axle
# (docs/convergence.md); solved by stepping (numerics.method auto, a train), u_el from
# the bogie's own steady state (foundation.q_reference: train; docs/trains.md).
domain: {L: 50.0, dx: 0.04}
numerics: {f_max: 0.0}
