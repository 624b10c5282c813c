# pitch_sim on a ROS 2 Kilted image: `ros2 run`, `ros2 launch`, `ros2 bag` and `ros2 topic` work here.
#
#   docker build -t pitch_sim .
#   docker run --rm --cap-add SYS_NICE --ulimit rtprio=99 pitch_sim ros2 run pitch_sim_pkg vehicle_node
#   docker compose up          # the simulator and a listener in two containers (compose.yaml)
#   docker run --rm -p 8765:8765 pitch_sim ros2 launch pitch_sim_pkg pitch_sim.launch.py \
#       foxglove:=true foxglove_host:=0.0.0.0      # live view: Foxglove -> ws://localhost:8765
#
# NOT BUILT on the development machines (no Docker daemon there); tests/test_dockerfile.py,
# tests/test_docker_lint.py and tests/test_docker_discovery.py check what can be checked without
# one (README.md, "Docker", lists what stays unverified). It mirrors the local bootstrap: the same
# ROS packages (from apt instead of PyPI wheels), the same pinned Python packages, the same colcon
# build of src/.
FROM ros:kilted-ros-base

ARG DEBIAN_FRONTEND=noninteractive
# apt twins of the pinned ros-* wheels in requirements.txt, plus what only the image has
# (ros2 CLI, launch, rosbag2 with its MCAP storage plugin). Not version-pinned: the ROS apt
# repository keeps only the latest build of each package, so a pin would break the next build.
# hadolint ignore=DL3008
RUN apt-get update && apt-get install -y --no-install-recommends \
      ros-kilted-rclpy \
      ros-kilted-std-msgs \
      ros-kilted-std-srvs \
      ros-kilted-builtin-interfaces \
      ros-kilted-rosgraph-msgs \
      ros-kilted-rcl-interfaces \
      ros-kilted-ament-index-python \
      ros-kilted-rmw-fastrtps-cpp \
      ros-kilted-ament-cmake \
      ros-kilted-ament-cmake-python \
      ros-kilted-rosidl-default-generators \
      ros-kilted-rosidl-default-runtime \
      ros-kilted-ros2run \
      ros-kilted-ros2launch \
      ros-kilted-launch-ros \
      ros-kilted-ros2bag \
      ros-kilted-rosbag2-storage-mcap \
      ros-kilted-ros2topic \
      python3-pip \
      build-essential cmake \
    && rm -rf /var/lib/apt/lists/*

# The Python packages at requirements.txt's versions, not Ubuntu's older numpy/scipy: the
# constraint file pins their dependencies too. Wheels only: each has a cp312 wheel at its pin,
# resolved by hand (README.md, "Docker"). --ignore-installed: pip cannot uninstall the apt
# python3-numpy the ROS packages pull in (no RECORD file); the pinned copies go to /usr/local,
# which comes first on sys.path.
COPY requirements.txt /tmp/pitch_sim_requirements.txt
RUN pip3 install --break-system-packages --no-cache-dir --ignore-installed --only-binary=:all: \
      --constraint /tmp/pitch_sim_requirements.txt \
      numpy scipy matplotlib pyyaml lz4 zstandard dask distributed pyarrow \
      foxglove-sdk==0.30.3 mcap==1.6.0 mcap-ros2-support==0.6.0 rosbags==0.11.9 tqdm==4.70.1

WORKDIR /ros2_ws
COPY src/ src/
RUN . /opt/ros/kilted/setup.sh \
 && colcon build --symlink-install --event-handlers console_cohesion+ --cmake-args -DBUILD_TESTING=OFF

COPY docker/entrypoint.sh /pitch_sim_entrypoint.sh
# Discovery is left at ROS's default (ROS_AUTOMATIC_DISCOVERY_RANGE unset = SUBNET), as in ROS's
# own images: other containers on the network and the host must see /sprung/pitch.
# Bags default to /ros2_ws/bags (mount a host directory there).
ENV PITCH_SIM_ROOT=/ros2_ws
# `docker stop` sends what a ROS node takes as Ctrl-C (the recorder closes its bag, the vehicle
# prints its timing summary); as PID 1 a process without a SIGTERM handler would ignore SIGTERM.
STOPSIGNAL SIGINT
# pitch-foxglove's WebSocket (foxglove.sdk.v1); listen on 0.0.0.0 in the container to reach it
EXPOSE 8765
ENTRYPOINT ["/pitch_sim_entrypoint.sh"]
CMD ["ros2", "run", "pitch_sim_pkg", "vehicle_node"]
