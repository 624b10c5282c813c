# The paper's ride measures over a set of samples (a sliding window or the whole run).
float64 duration                 # time covered (s)
uint64 sample_count              # samples in the statistics
float64 rms_pitch_accel          # rms pitch acceleration (rad/s^2)
float64 rms_vertical_accel       # sqrt(sum(rms_n^2)/5) over the 5 points front mount..rear mount (m/s^2)
float64[5] rms_vertical_accel_points  # rms vertical acceleration at each point, front first (m/s^2)
float64 dlc_front                # dynamic load coefficient, front: rms dynamic tire force / static (-)
float64 dlc_rear                 # (-)
float64 rms_travel_front         # rms suspension travel, front (m)
float64 rms_travel_rear          # (m)
float64 peak_pitch               # largest nose-down pitch angle (rad)
float64 peak_travel_front        # largest |deflection change| front (m)
float64 peak_travel_rear         # (m)
