# A distance-indexed segment of the road profile, shared by both axles (the rear axle sees the
# same road a wheelbase later). Elevation i is at distance start_distance + i*spacing.
std_msgs/Header header
uint64 segment_index             # increments with every new segment
float64 start_distance           # distance along the road of elevation[0] (m)
float64 spacing                  # distance between samples (m), > 0
float64[] elevation              # road elevation z0 (m), up positive
string road_class                # ISO 8608 class ("A".."H"), "flat", or "file" for a measured profile
float64 gd_n0                    # ISO 8608 displacement PSD at n0 = 0.1 cycle/m (m^3); 0 for flat/file
float64 waviness                 # ISO 8608 exponent w (-)
uint32 seed                      # random seed of the synthesized profile
