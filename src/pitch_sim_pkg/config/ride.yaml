# Scenario "ride": constant speed on a class B (medium) ISO 8608 road for a set duration, with
# the paper's linear ride model (Eq. 1). By default the road is the library's road_for_run()
# (seed 0, 0.05 m); with `pitch-graph ride --study-road [--record-s S] [--warmup-s S]` (or
# study_road: true below) it is the road, duration and warm-up of `pitch-study ride --method
# time`'s case for this road and speed, so pitch-tables on the bag gives that row exactly.
pitch_graph:
  ros__parameters:
    scenario: ride
    record: true
    road_for_run: true        # road length = wheelbase + V * duration (+ margin), as road_for_run
    study_road: false         # true: the time-domain study's road (record_s, warmup_s, seed settings)
vehicle_node:
  ros__parameters:
    mode: realtime
    fifo_priority: 10         # realtime: SCHED_FIFO for the stepping thread if permitted (else a warning)
    cpu: -1                   # -2: the last CPU for the stepping thread alone, busy-waiting (docs/NODES.md)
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
