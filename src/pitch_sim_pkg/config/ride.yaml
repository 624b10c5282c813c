# Scenario "ride": constant speed on a class B (medium) ISO 8608 road for a set duration, with
# the paper's linear ride model (Eq. 1), so the results equal `pitch-study ride --method time`
# on the same road (the road node synthesizes the library's road_for_run() samples).
pitch_graph:
  ros__parameters:
    scenario: ride
    record: true
    road_for_run: true        # road length = wheelbase + V * duration (+ margin), as road_for_run
vehicle_node:
  ros__parameters:
    mode: realtime
    fifo_priority: 10         # realtime: SCHED_FIFO for the stepping thread if permitted (else a warning)
    model: eq1
    config: I
    tuning: S1
    initial_speed_kmh: 70.0
    end: duration
    duration_s: 20.0
    road_input: topic
    brake_input: none
road_profile_node:
  ros__parameters:
    road: B
    seed: 0
    spacing_m: 0.05
brake_node:
  ros__parameters:
    demand_time_s: .inf
metrics_node:
  ros__parameters:
    window_s: 10.0
    publish_rate_hz: 10.0
