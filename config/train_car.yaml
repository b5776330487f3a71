# Fig. 8 of the paper (config/soft_to_stiff.yaml) under one four-axle car.
#   bogies:      two, each of two axles 2.5 m apart; bogie centres 17.5 m apart
#   axles:       bogie 1 at 0.0, 2.5 m; bogie 2 at 17.5, 20.0 m behind the leading axle
#   loads:       every axle at load.F0 = 80 kN on this rail
beam: {EI: 6.42e6, rho: 268.33}
foundation: {k_A: 83.33e6, k_B: 158.33e6, k_C: 233.33e6, k_D: 83.33e6, q: 1.1, zeta: 0.05}
transition: {p: 5.0, l_t: 0.1, x_tc: 35.0, direction: soft_to_stiff}
load: {F0: 80.0e3, speed: 0.95, speed_unit: c_min}
train: {axle_offsets: [0.0, 2.5, 17.5, 20.0]}
# dx 0.1 m, not config/soft_to_stiff.yaml's 0.04 m (memory): the car's yielded zone spreads
# back along the soft side and the superposition method's candidate set Y with it (148, 235,
# 362 nodes in its first three passages at dx 0.1 m, 2000 Hz: 14 GB; the fourth yields at
# x = 0, docs/trains.md); dx 0.04 m makes Y 2.5 times larger (an estimate, not run). A_pl
# at dx 0.1 m for a single axle: -0.36 % from the converged value at Fig. 8's case, -3.5 %
# at zeta 0.20 (docs/convergence.md)
domain: {L: 50.0, dx: 0.1}
numerics: {f_max: 2000.0}
