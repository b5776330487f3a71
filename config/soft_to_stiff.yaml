# Fig. 8 of the paper: soft-to-stiff, l_t = 0.1 m, x_tc = 35 m, v = 0.95 c_min, zeta = 0.05.
beam: {EI: 6.42e6, rho: 268.33}
foundation: {k_A: 83.33e6, k_B: 158.33e6, k_C: 233.33e6, k_D: 83.33e6, q: 1.1, zeta: 0.05}
transition: {p: 5.0, l_t: 0.1, x_tc: 35.0, direction: soft_to_stiff}
load: {F0: 80.0e3, speed: 0.95, speed_unit: c_min}
domain: {L: 50.0, dx: 0.04}
# A_pl by superposition with the impulses, against its converged value (docs/convergence.md):
# -0.09 % here, -0.28 % at foundation.zeta 0.2, +0.04 % at load.speed 1.05 (8 GB, 1 min);
# at dx 0.1 m -0.36, -3.5, -0.08 %, at dx 0.05 m 1.5 % off at 1.05.
# numerics.f_max and numerics.load are left to the method: 1000 Hz and the impulses, and for
# numerics.method=sequential 0.3 v / dx (3000 Hz here) and the cubic kernel: its restarts
# need them (docs/convergence.md)
numerics: {f_max: 0.0, load: ''}
