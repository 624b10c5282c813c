#!/usr/bin/env bash
# Source ROS 2 Kilted and the pitch_sim workspace, then run the given command. Like setup.sh
# locally, the package's console scripts also run by name (pitch-graph, pitch-tables, ...).
# Nothing here narrows DDS discovery: tests/test_docker_discovery.py checks it stays so.
set -e
# shellcheck source=/dev/null
. /opt/ros/kilted/setup.bash
# shellcheck source=/dev/null
. /ros2_ws/install/setup.bash
export PATH="/ros2_ws/install/pitch_sim_pkg/lib/pitch_sim_pkg:$PATH"
exec "$@"
