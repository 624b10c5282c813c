# pitch_sim on a ROS 2 Kilted image: `ros2 run`, `ros2 launch`, `ros2 bag` and `ros2 topic` work here.
#
#   docker build -t pitch_sim .
#   docker run --rm pitch_sim ros2 run pitch_sim_pkg vehicle_node
#   docker run --rm pitch_sim ros2 launch pitch_sim_pkg pitch_sim.launch.py scenario:=braking
#   docker run --rm -p 8765:8765 pitch_sim ros2 launch pitch_sim_pkg pitch_sim.launch.py \
#       foxglove:=true foxglove_host:=0.0.0.0      # live view: Foxglove -> ws://localhost:8765
#
# NOT BUILT on the development machines (no Docker daemon there); tests/test_dockerfile.py checks
# what can be checked without one. It mirrors the local bootstrap: the same ROS packages (from apt
# instead of PyPI wheels), the same pinned Python packages, the same colcon build of src/.
FROM ros:kilted-ros-base

ARG DEBIAN_FRONTEND=noninteractive
# apt twins of the pinned ros-* wheels in requirements.txt, plus what only the image has
# (ros2 CLI, launch, rosbag2 with its MCAP storage plugin).
RUN apt-get update && apt-get install -y --no-install-recommends \
      ros-kilted-rclpy \
      ros-kilted-std-msgs \
      ros-kilted-std-srvs \
      ros-kilted-builtin-interfaces \
      ros-kilted-rosgraph-msgs \
      ros-kilted-rcl-interfaces \
      ros-kilted-rmw-fastrtps-cpp \
      ros-kilted-ament-cmake \
      ros-kilted-ament-cmake-python \
      ros-kilted-rosidl-default-generators \
      ros-kilted-rosidl-default-runtime \
      ros-kilted-ros2launch \
      ros-kilted-launch-ros \
      ros-kilted-ros2bag \
      ros-kilted-rosbag2-storage-mcap \
      ros-kilted-ros2topic \
      python3-pip python3-numpy python3-scipy python3-yaml python3-matplotlib \
      build-essential cmake \
    && rm -rf /var/lib/apt/lists/*

# The same pins as requirements.txt for what Ubuntu does not package.
RUN pip3 install --break-system-packages --no-cache-dir \
      foxglove-sdk==0.30.3 mcap==1.6.0 mcap-ros2-support==0.6.0 rosbags==0.11.9 tqdm==4.70.1

WORKDIR /ros2_ws
COPY src/ src/
RUN . /opt/ros/kilted/setup.sh \
 && colcon build --symlink-install --event-handlers console_cohesion+ --cmake-args -DBUILD_TESTING=OFF

COPY docker/entrypoint.sh /pitch_sim_entrypoint.sh
ENV ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
# pitch-foxglove's WebSocket (foxglove.sdk.v1); listen on 0.0.0.0 in the container to reach it
EXPOSE 8765
ENTRYPOINT ["/pitch_sim_entrypoint.sh"]
CMD ["ros2", "run", "pitch_sim_pkg", "vehicle_node"]
