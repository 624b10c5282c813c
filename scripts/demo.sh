#!/usr/bin/env bash
# The main job of `make demo`: run the node graph live and print a readable summary.
set -eo pipefail
cd "$(dirname "$0")/.."
source setup.sh
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-$(( ($$ % 100) + 1 ))}
echo "demo: smoke_talker -> smoke_listener over DDS (ROS_DOMAIN_ID=$ROS_DOMAIN_ID)"
smoke_listener --ros-args -p count:=50 &
listener=$!
timeout 60 smoke_talker --ros-args -p count:=50
wait $listener
echo "demo: done"
