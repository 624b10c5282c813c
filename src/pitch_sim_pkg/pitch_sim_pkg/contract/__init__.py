"""The ROS-free graph contract of pitch_sim: topics, step clock, field maps, flow control, QoS intents."""
