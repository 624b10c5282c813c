# Design space of `pitch-study explore` (core/explore.py): tune the springs and dampers of a
# truck for ride (frequency domain) and braking pitch, laden and half-laden, with +-5 % mass
# and inertia uncertainty. Run:
#   pitch-study explore --config I --space src/pitch_sim_pkg/config/explore_example.yaml --plot out/
space:                        # ranges [low, high]; one number = fixed
  ksf: [150.0e3, 500.0e3]     # front spring rate (N/m)
  ksr: [400.0e3, 800.0e3]     # rear spring rate (N/m)
  # or instead of ksf/ksr:  pm: [-0.2, 0.2]  and  kb: [800.0e3, 1000.0e3]
  damping_ratio_front: [0.15, 0.35]   # omit both: damping follows the springs (vehicle's damping_ratio)
  damping_ratio_rear: [0.15, 0.35]
samples: 32                   # scrambled Sobol points (--samples overrides)
seed: 1
loads:                        # payload: point mass (kg) at payload_x_m ahead of the sprung c.g.
  - name: laden
    payload_kg: 0
  - name: rear_heavy
    payload_kg: 2000
    payload_x_m: -1.0
ride:
  method: freq                # freq (exact) or time (1 ms simulation; road_seeds seeds per case)
  roads: [smooth, medium, rough]
  speeds_kmh: [30, 50, 70, 90, 110]
braking:                      # the paper's treadle program from 100 km/h on a flat road
  initial_speed_kmh: 100
  target_pressure_kpa: 172
objectives: [nca_pitch, ncd, peak_pitch]
constraints:
  - ncst < 1.1
  - peak_travel < 0.08
uncertainty:
  draws: 4                    # Monte Carlo draws per load case (seeded per case)
  seed: 7
  spread: {ms: 0.05, Is: 0.05}
