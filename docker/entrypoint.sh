#!/usr/bin/env bash
# Source ROS 2 Kilted and the pitch_sim workspace, then run the given command.
set -e
. /opt/ros/kilted/setup.bash
. /ros2_ws/install/setup.bash
exec "$@"
