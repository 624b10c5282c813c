# Online ride and braking metrics of a run, computed by metrics_node (O(1) per sample).
std_msgs/Header header           # stamp: simulation time of the last sample included
RideStatistics window            # over the last window_length seconds
RideStatistics cumulative        # since the start of the run
float64 window_length            # sliding window length (s)
float64 max_decel                # largest deceleration so far (m/s^2), >= 0
float64 stop_time                # time from brake demand to V < stop speed (s); NaN until stopped
float64 stop_distance            # distance from brake demand to V < stop speed (m); NaN until stopped
uint64 stale_road_steps          # steps the vehicle ran on a held road value
uint64 stale_brake_steps         # steps the vehicle ran on a held brake command
uint64 samples_missed            # step-index gaps seen by the metrics node
