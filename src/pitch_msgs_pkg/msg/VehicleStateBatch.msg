# Consecutive VehicleState samples in one message: fewer, larger messages let recording keep up
# with lockstep mode (about 100 us of CPU per received message in rclpy, TOOLCHAIN.md).
std_msgs/Header header           # stamp: simulation time of the last sample
VehicleState[] samples           # in step order, no gaps
