# Scenario "braking": the paper's Sec. 6. 100 km/h on a flat road, configuration I S1, the
# paper's brake program demanded at t = 0 (core.brake_actuation.BrakeActuation); the run ends at
# V < stop_speed_mps. Every value not set here is the node's default, from the core
# (docs/NODES.md, "Parameters"); only what this scenario chooses on purpose is written here.
# ROS 2 params-file format: usable by `pitch-graph braking` and `ros2 launch pitch_sim_pkg
# pitch_sim.launch.py scenario:=braking`. The `pitch_graph` section is read by the launchers only.
pitch_graph:
  ros__parameters:
    scenario: braking
    record: true
vehicle_node:
  ros__parameters:
    mode: realtime            # the scenario's mode (pitch-graph --mode overrides it)
    # cpu: -2                 # the last CPU for the stepping thread alone, busy-waiting (docs/NODES.md)
    end: stop                 # a braking run ends at the stop
    duration_s: 30.0          # longest stop (s): as simulate_stop's max_time_s
road_profile_node:
  ros__parameters:
    length_m: 1000.0          # a stop from 100 km/h needs well under 100 m: no 5 km road
metrics_node:
  ros__parameters:
    window_s: 1.0             # peak measures over 1 s windows: a stop lasts a few seconds
