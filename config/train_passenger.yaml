# Fig. 8 of the paper (config/soft_to_stiff.yaml) under a passenger train of N = 4 cars.
#   car:         four axles as config/train_car.yaml (bogies of 2.5 m, centres 17.5 m apart),
#                24.5 m long over the buffers (3.5 m from each bogie centre to the buffers)
#   car c:       axles at 24.5 c + (0.0, 2.5, 17.5, 20.0) m behind the leading axle, c < N
#   loads:       every axle at load.F0 = 80 kN on this rail; 16 axles, 93.5 m first to last
#   another N:   extend train.axle_offsets by 24.5 m per car (at most 4 domain.L in all)
beam: {EI: 6.42e6, rho: 268.33}
foundation: {k_A: 83.33e6, k_B: 158.33e6, k_C: 233.33e6, k_D: 83.33e6, q: 1.1, zeta: 0.05}
transition: {p: 5.0, l_t: 0.1, x_tc: 35.0, direction: soft_to_stiff}
load: {F0: 80.0e3, speed: 0.95, speed_unit: c_min}
train:
  axle_offsets: [0.0, 2.5, 17.5, 20.0, 24.5, 27.0, 42.0, 44.5,
                 49.0, 51.5, 66.5, 69.0, 73.5, 76.0, 91.0, 93.5]
# Solved by numerics.method stepping (w_A plus a time-stepped correction: its cost does
# not grow with the train; docs/trains.md), 16 steps per output step: A_pl within 0.1 %
# of Newmark on this grid. u_el is q times the train's own peak steady-state settlement
# (foundation.q_reference: train); q_reference: axle gives the single axle's.
domain: {L: 50.0, dx: 0.04}
numerics: {f_max: 1000.0, method: stepping, substeps: 16}
