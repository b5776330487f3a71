# Fig. 8 of the paper (config/soft_to_stiff.yaml) under one four-axle car.
#   bogies:      two, each of two axles 2.5 m apart; bogie centres 17.5 m apart
#   axles:       bogie 1 at 0.0, 2.5 m; bogie 2 at 17.5, 20.0 m behind the leading axle
#   loads:       every axle at load.F0 = 80 kN on this rail
beam: {EI: 6.42e6, rho: 268.33}
foundation: {k_A: 83.33e6, k_B: 158.33e6, k_C: 233.33e6, k_D: 83.33e6, q: 1.1, zeta: 0.05}
transition: {p: 5.0, l_t: 0.1, x_tc: 35.0, direction: soft_to_stiff}
load: {F0: 80.0e3, speed: 0.95, speed_unit: c_min}
train: {axle_offsets: [0.0, 2.5, 17.5, 20.0]}
# Solved by numerics.method stepping (w_A plus a time-stepped correction: its cost does
# not grow with the train; docs/trains.md), 16 steps per output step. u_el is q times the
# train's own peak steady-state settlement (foundation.q_reference: train); q_reference:
# axle gives the single axle's. At dx 0.005 m A_pl is within 0.2 % of its converged value,
# -7.36e-4 m^2 (18 s, 4.3 GB); coarser grids move it by up to 4 % (3.9 % at dx 0.04 m, in
# 1.3 s): docs/trains.md, convergence in dx.
domain: {L: 50.0, dx: 0.005}
numerics: {f_max: 1000.0, method: stepping, substeps: 16}
