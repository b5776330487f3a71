# Two passages of the soft-to-stiff case's train, with config/track_response.yaml for the
# case (speed, c_min, domain):
#   ros2 run transrad_ros train_simulator --ros-args --params-file config/track_response.yaml \
#       --params-file config/train_simulator.yaml
/**/train_simulator:
  ros__parameters:
    start_position: -10.0     # [m], before the domain
    end_position: 0.0         # [m]; 0: domain.L + train length + numerics.tail + 1 m
    rate: 1000.0              # [Hz] of simulated time
    passages: 2
    pause: 0.1                # [s] of simulated time between passages
    acceleration: 0.0         # [m/s^2]; the track node keeps the entry velocity
    time_scale: 0.02          # simulated s per wall s; 1.0 is real time (docs/ros.md: the node there)
    wait_for_subscriber: 120.0  # [s] of wall time to wait for the track node (its set-up: 15-30 s)
