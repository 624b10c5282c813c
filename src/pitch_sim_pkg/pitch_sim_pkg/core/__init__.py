"""The physics core of pitch_sim: pure functions and frozen dataclasses over numpy/scipy.

Nothing in this package imports rclpy; the ROS nodes in ``pitch_sim_pkg.nodes`` are thin
adapters around it, and it is tested and benchmarked without ROS.
"""
