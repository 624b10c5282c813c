"""Command-line tools of pitch_sim (no ROS needed unless a subcommand runs the graph)."""
