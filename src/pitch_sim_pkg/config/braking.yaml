# Scenario "braking": the paper's Sec. 6. 100 km/h on a flat road, brake demand at t = 0
# (0.75 s reaction + lag, 0.25 s rise to 172 kPa, 98.2 N m/kPa), run ends at V < 1 m/s.
# ROS 2 params-file format: usable by `pitch-graph braking` and `ros2 launch pitch_sim_pkg
# pitch_sim.launch.py scenario:=braking`. The `pitch_graph` section is read by the launchers only.
pitch_graph:
  ros__parameters:
    scenario: braking
    record: true
vehicle_node:
  ros__parameters:
    mode: realtime
    fifo_priority: 10         # realtime: SCHED_FIFO for the stepping thread if permitted (else a warning)
    cpu: -1                   # -2: the last CPU for the stepping thread alone, busy-waiting (docs/NODES.md)
    model: eq20
    config: I
    tuning: S1
    initial_speed_kmh: 100.0
    end: stop
    stop_speed_mps: 1.0
    duration_s: 30.0          # longest stop (s): as simulate_stop's max_time_s
    road_input: topic
    brake_input: topic
road_profile_node:
  ros__parameters:
    road: flat
    length_m: 1000.0
brake_node:
  ros__parameters:
    demand_time_s: 0.0
    reaction_lag_s: 0.75
    rise_time_s: 0.25
    target_pressure_kpa: 172.0
    torque_gain_nm_per_kpa: 98.2
metrics_node:
  ros__parameters:
    window_s: 1.0
    publish_rate_hz: 10.0
    stop_speed_mps: 1.0
