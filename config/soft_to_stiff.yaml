# Fig. 8 of the paper: soft-to-stiff, l_t = 0.1 m, x_tc = 35 m, v = 0.95 c_min, zeta = 0.05.
beam: {EI: 6.42e6, rho: 268.33}
foundation: {k_A: 83.33e6, k_B: 158.33e6, k_C: 233.33e6, k_D: 83.33e6, q: 1.1, zeta: 0.05}
transition: {p: 5.0, l_t: 0.1, x_tc: 35.0, direction: soft_to_stiff}
load: {F0: 80.0e3, speed: 0.95, speed_unit: c_min}
domain: {L: 50.0, dx: 0.1}
# A_pl by superposition with the impulses: 0.36 % from the converged value here, 0.08 % at
# load.speed 1.05; 3.5 % at foundation.zeta 0.2. domain.dx 0.04 meets 0.5 % in all three
# (docs/convergence.md); f_max 2000 Hz for the sequential method
numerics: {f_max: 2000.0}
