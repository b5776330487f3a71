# Fig. 8 of the paper (config/soft_to_stiff.yaml) under a two-axle bogie.
#   axles:       2.5 m apart (wheelbase of the bogie), each at load.F0 = 80 kN on this rail
#   offsets:     0.0, 2.5 m behind the leading axle
beam: {EI: 6.42e6, rho: 268.33}
foundation: {k_A: 83.33e6, k_B: 158.33e6, k_C: 233.33e6, k_D: 83.33e6, q: 1.1, zeta: 0.05}
transition: {p: 5.0, l_t: 0.1, x_tc: 35.0, direction: soft_to_stiff}
load: {F0: 80.0e3, speed: 0.95, speed_unit: c_min}
train: {axle_offsets: [0.0, 2.5]}
# dx 0.1 m as the cars (config/train_car.yaml), not config/soft_to_stiff.yaml's 0.04 m: a
# bogie at dx 0.04 m has not been run (its candidate set's memory is not known); its A_pl
# was checked against Newmark at this resolution (tests/test_train.py). A_pl at dx 0.1 m for
# a single axle: -0.36 % from the converged value at Fig. 8's case, -3.5 % at zeta 0.20
domain: {L: 50.0, dx: 0.1}
numerics: {f_max: 2000.0}
