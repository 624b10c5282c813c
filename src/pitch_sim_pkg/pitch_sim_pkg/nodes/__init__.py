"""ROS 2 nodes of pitch_sim: parameters in, core calls, messages out. No physics here."""
