"""The ROS-free graph contract: what the nodes, the CLIs, the bags and the launcher agree on."""
