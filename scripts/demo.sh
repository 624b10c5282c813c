#!/usr/bin/env bash
# `make demo`: the paper's braking scenario (Sec. 6) live through the real node graph, in realtime
# mode (1 kHz, paced by the wall clock), ending with the metrics summary.
set -eo pipefail
cd "$(dirname "$0")/.."
source setup.sh
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-$(( ($$ % 100) + 1 ))}
export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
cmd=(pitch-graph braking --mode realtime "$@")
echo "demo: ${cmd[*]}   (ROS_DOMAIN_ID=$ROS_DOMAIN_ID)"
echo "demo: configuration I, tuning S1, 100 km/h, flat road, brake demand at t = 0, stop at V < 1 m/s"
timeout --signal=INT 90 "${cmd[@]}"
echo "demo: done"
