# Validation case of Sect. 4.1 / Fig. 7: linear, abrupt soft-to-stiff jump at x = 25 m.
beam: {EI: 6.42e6, rho: 268.33}
foundation: {zeta: 0.05, plastic: false}
transition: {p: 5.0, l_t: 0.0, x_tc: 25.0, direction: soft_to_stiff}
load: {F0: 80.0e3, speed: 0.95, speed_unit: c_min}
domain: {L: 50.0, dx: 0.05}
numerics: {f_max: 1000.0}
