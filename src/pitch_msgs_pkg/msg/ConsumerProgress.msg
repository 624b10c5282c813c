# Flow control for lockstep mode: a consumer (recorder, metrics) reports the last simulation step
# it has fully processed; the vehicle never runs more than a bounded number of steps ahead.
std_msgs/Header header
string consumer                  # consumer name (unique per process)
uint64 last_step                 # last step index fully processed
