# Fig. 8 of the paper (config/soft_to_stiff.yaml) under a single axle: the paper's moving load.
#   axle:        x = 0 (the leading and only axle), load.F0 = 80 kN on this rail
beam: {EI: 6.42e6, rho: 268.33}
foundation: {k_A: 83.33e6, k_B: 158.33e6, k_C: 233.33e6, k_D: 83.33e6, q: 1.1, zeta: 0.05}
transition: {p: 5.0, l_t: 0.1, x_tc: 35.0, direction: soft_to_stiff}
load: {F0: 80.0e3, speed: 0.95, speed_unit: c_min}
train: {axle_offsets: [0.0]}
# config/soft_to_stiff.yaml's resolution: A_pl within 0.5 % (docs/convergence.md)
domain: {L: 50.0, dx: 0.04}
# numerics.f_max and numerics.load are left to the method: 1000 Hz and the impulses, and for
# numerics.method=sequential 0.3 v / dx (3000 Hz here) and the cubic kernel: its restarts
# need them (docs/convergence.md)
numerics: {f_max: 0.0, load: ''}
