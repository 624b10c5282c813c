# Scenario "ride": constant speed on a class B (medium) ISO 8608 road for a set duration, with
# the paper's linear ride model (Eq. 1), configuration I S1. By default the road is the
# library's road_for_run() (seed 0, 0.05 m); with `pitch-graph ride --study-road [--record-s S]
# [--warmup-s S]` (or study_road: true below) it is the road, duration and warm-up of
# `pitch-study ride --method time`'s case for this road and speed, so pitch-tables on the bag
# gives that row exactly. Every value not set here is the node's default (docs/NODES.md).
pitch_graph:
  ros__parameters:
    scenario: ride
    record: true
    road_for_run: true        # road length = wheelbase + V * duration (+ margin), as road_for_run
    study_road: false         # true: the time-domain study's road (record_s, warmup_s, seed settings)
vehicle_node:
  ros__parameters:
    mode: realtime            # the scenario's mode (pitch-graph --mode overrides it)
    # cpu: -2                 # the last CPU for the stepping thread alone, busy-waiting (docs/NODES.md)
    model: eq1                # the linear ride model
    initial_speed_kmh: 70.0
    end: duration
    duration_s: 20.0
    brake_input: none         # a ride never brakes
road_profile_node:
  ros__parameters:
    road: B
    seed: 0                   # road_for_run()'s seed and spacing, written out: the bag says which road
    spacing_m: 0.05
brake_node:
  ros__parameters:
    demand_time_s: .inf       # no demand (a brake node started by ros2 launch stays idle)
