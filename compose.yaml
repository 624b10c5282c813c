# The simulator in one container, a listener in another, on one bridge network:
#   docker compose up --build        # the listener prints the rate of /sprung/pitch
# The same as two `docker run` lines: README.md, "Docker". Not run here (no Docker daemon).
name: pitch_sim

services:
  sim:
    build: .
    image: pitch_sim
    command: ["ros2", "run", "pitch_sim_pkg", "vehicle_node"]
    # The vehicle's realtime stepping thread: negative niceness and SCHED_FIFO need CAP_SYS_NICE;
    # rtprio is the SCHED_FIFO priority limit (RLIMIT_RTPRIO). Without them the node warns
    # "could not raise the scheduling priority: ..." and runs at normal priority.
    cap_add: [SYS_NICE]
    ulimits:
      rtprio: 99
    volumes:
      - ./bags:/ros2_ws/bags
    networks: [ros]

  listener:
    # Its own `build` too (the same image, from cache): older compose versions try to pull an
    # image another service builds, and fail.
    build: .
    image: pitch_sim
    depends_on: [sim]
    command: ["ros2", "topic", "hz", "/sprung/pitch"]
    networks: [ros]

networks:
  ros:
    driver: bridge
