#!/usr/bin/env bash
# Build the colcon workspace ros2_ws/ (sources in ../src) against the venv's ROS wheels.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
. .venv/bin/activate
# The venv root is the ROS prefix: without this, "No 'rosidl_typesupport_c' found".
export AMENT_PREFIX_PATH=$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}
export CMAKE_PREFIX_PATH=$VIRTUAL_ENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}
cd ros2_ws
colcon --log-base log build --base-paths "$root/src" --build-base build --install-base install \
  --symlink-install --event-handlers console_cohesion+ \
  --cmake-args -DBUILD_TESTING=OFF -DPython3_EXECUTABLE="$VIRTUAL_ENV/bin/python"
