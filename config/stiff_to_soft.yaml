# Fig. 9 of the paper: stiff-to-soft, l_t = 0.1 m, x_tc = 10 m, v = 0.95 c_min (soft side).
beam: {EI: 6.42e6, rho: 268.33}
foundation: {k_A: 83.33e6, k_B: 158.33e6, k_C: 233.33e6, k_D: 83.33e6, q: 1.1, zeta: 0.05}
transition: {p: 5.0, l_t: 0.1, x_tc: 10.0, direction: stiff_to_soft}
load: {F0: 80.0e3, speed: 0.95, speed_unit: c_min}
domain: {L: 50.0, dx: 0.04}
# the resolution of config/soft_to_stiff.yaml (A_pl within 0.5 % in the cases of
# docs/convergence.md)
# numerics.f_max and numerics.load are left to the method: 1000 Hz and the impulses, and for
# numerics.method=sequential 0.3 v / dx (3000 Hz here) and the cubic kernel: its restarts
# need them (docs/convergence.md)
numerics: {f_max: 0.0, load: ''}
