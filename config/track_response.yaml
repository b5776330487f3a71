# The paper's soft-to-stiff case (Fig. 8, config/soft_to_stiff.yaml) at dx 0.04 m and 1000 Hz,
# solved by stepping (the default numerics.method) at 4 steps per output sample
# (h = dt / 4 = 44 us): A_pl is within 0.5 % of the converged value in Fig. 8 (-0.09 %), at
# zeta 0.20 (-0.35 %) and at 1.05 c_min (-0.08 %), and within 0.14 % of 16 steps (the batch
# default) in each (docs/convergence.md). Its solver streams every passage at 2.5-4 times real
# time; the node, fed at real time with its recordings, keeps every frame, latency max
# 18-41 ms on a 2-core machine (docs/ros.md). -p domain.dx:=0.1 is faster still,
# with A_pl -0.36 % off in Fig. 8 but -3.5 % at zeta 0.20. Frames every 5th output sample:
# 1.13 kHz. A train streams at -p numerics.substeps:=2: the car with latency max 18-25 ms,
# the passenger train with every frame (docs/trains.md, The node).
# The /** section is the case, read by every node (the train simulator takes c_min, the
# domain and the speed from it); the /**/track_response section holds the node's own
# settings, in any namespace. A -p name:=value on the command line wins over both.
# Pass this file to both nodes:
#   ros2 run transrad_ros track_response --ros-args --params-file config/track_response.yaml
#   ros2 run transrad_ros train_simulator --ros-args --params-file config/track_response.yaml \
#       --params-file config/train_simulator.yaml
/**:
  ros__parameters:
    beam: {EI: 6.42e6, rho: 268.33}
    foundation: {k_A: 83.33e6, k_B: 158.33e6, k_C: 233.33e6, k_D: 83.33e6, q: 1.1,
                 zeta: 0.05, plastic: true}
    transition: {p: 5.0, l_t: 0.1, x_tc: 35.0, direction: soft_to_stiff}
    load: {F0: 80.0e3, speed: 0.95, speed_unit: c_min}
    domain: {L: 50.0, dx: 0.04}
    numerics: {f_max: 1000.0, tail: 10.0, method: stepping, substeps: 4}
/**/track_response:
  ros__parameters:
    mcap_path: out/{namespace}/{name}_{time}/{name}.mcap   # one bag folder per node and start
    rrd_path: out/{namespace}/{name}_{time}/{name}.rrd     # Rerun recording beside it
    rerun_url: ''                     # e.g. rerun+http://127.0.0.1:9876/proxy to stream too
    velocity_tolerance: 0.02          # relative speed change that restarts the solver
    position_tolerance: 0.5           # [m] position jump that refuses a message
    max_speed: 1000.0                 # [m/s] faster odometry is refused
    max_lag: 0.1                      # [s] behind the stamps: publish only the newest frames
    decimation: 5                     # publish every n-th solver frame (dt 0.177 ms here)
    rerun_decimation: 33              # to Rerun every 33rd frame: 30 a simulated second, 2 ms each
    status_period: 0.5                # [s] between track/status messages
