# Pitch motion of the sprung mass, published on /sprung/pitch every 1 ms simulation step.
# Sign convention (ISO 8855 / REP-103): pitch is a rotation about +y (pointing left), so
# positive pitch is NOSE-DOWN. Values are deviations from static equilibrium.
# header.stamp: simulation time of the sample; header.frame_id: "sprung_cg".
std_msgs/Header header
uint64 step            # simulation step index (1 ms steps since the start of the run)
float64 pitch          # pitch angle phi (rad), positive nose-down
float64 pitch_rate     # d(phi)/dt (rad/s)
float64 pitch_accel    # d2(phi)/dt2 (rad/s^2)
