"""What can be checked of the Dockerfile without a Docker daemon (none exists on our machines).

- its base image is the ROS distribution of the pinned wheels;
- every apt ROS package it installs is the twin of a pinned wheel, except the documented
  image-only tools (ros2 CLI, launch, rosbag2), and every pinned ROS wheel the nodes import is
  installed from apt;
- its pip pins equal requirements.txt's;
- the commands the README and the Dockerfile run exist as console scripts / launch files.
"""

from __future__ import annotations

import ast
import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parents[1]
DOCKERFILE = (ROOT / "Dockerfile").read_text()

# rclpy's major version per ROS 2 distribution (the wheels carry no distro name).
RCLPY_MAJOR_TO_DISTRO = {3: "humble", 4: "iron", 7: "jazzy", 9: "kilted", 10: "rolling"}

# apt packages with no PyPI wheel here: the reason the image exists.
IMAGE_ONLY = {"ros2launch", "launch-ros", "ros2bag", "rosbag2-storage-mcap", "ros2topic"}

# ROS wheels the project's nodes and message build need at run/build time.
REQUIRED_TWINS = {"rclpy", "std-msgs", "std-srvs", "rmw-fastrtps-cpp", "rosidl-default-generators",
                  "rosidl-default-runtime", "builtin-interfaces", "rosgraph-msgs", "rcl-interfaces",
                  "ament-cmake", "ament-cmake-python"}


def pins() -> dict[str, str]:
    out = {}
    for line in (ROOT / "requirements.txt").read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            name, _, version = line.partition("==")
            assert version, f"requirements.txt line {line!r} is not an exact pin"
            out[name.lower().replace("_", "-")] = version
    return out


def apt_ros_packages() -> set[str]:
    return set(re.findall(r"\bros-kilted-([a-z0-9-]+)", DOCKERFILE))


def test_base_image_matches_wheel_distribution():
    base = re.search(r"^FROM\s+ros:([a-z]+)", DOCKERFILE, re.M)
    assert base, "Dockerfile must start FROM a ros:<distro> image"
    major = int(pins()["ros-rclpy"].split(".")[0])
    assert RCLPY_MAJOR_TO_DISTRO[major] == base.group(1)
    assert apt_ros_packages(), "no ros-kilted-* apt packages found"
    distros = set(re.findall(r"\bros-([a-z]+)-", DOCKERFILE)) & set(RCLPY_MAJOR_TO_DISTRO.values())
    assert distros == {base.group(1)}, f"apt packages of several distributions: {distros}"


def test_every_apt_ros_package_is_a_pinned_wheel_or_image_only():
    p = pins()
    for pkg in sorted(apt_ros_packages() - IMAGE_ONLY):
        assert f"ros-{pkg}" in p, f"apt ros-kilted-{pkg} has no pinned wheel ros-{pkg} in requirements.txt"
    missing = REQUIRED_TWINS - apt_ros_packages()
    assert not missing, f"pinned wheels with no apt twin in the Dockerfile: {sorted(missing)}"


def test_pip_pins_match_requirements():
    p = pins()
    docker_pins = re.findall(r"([A-Za-z0-9_.-]+)==([0-9][A-Za-z0-9.]*)", DOCKERFILE)
    assert docker_pins, "the Dockerfile pins no pip packages"
    for name, version in docker_pins:
        assert p.get(name.lower()) == version, f"Dockerfile pins {name}=={version}, requirements.txt {p.get(name.lower())}"


def console_scripts() -> set[str]:
    tree = ast.parse((ROOT / "src/pitch_sim_pkg/setup.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and any(getattr(t, "id", "") == "CONSOLE_SCRIPTS" for t in node.targets):
            return {ast.literal_eval(e).split("=")[0].strip() for e in node.value.elts}
    raise AssertionError("CONSOLE_SCRIPTS not found in setup.py")


def test_commands_run_in_the_image_exist():
    scripts = console_scripts()
    texts = DOCKERFILE + (ROOT / "README.md").read_text()
    runs = set(re.findall(r"ros2 run pitch_sim_pkg ([A-Za-z0-9_-]+)", texts))
    assert "vehicle_node" in runs
    assert runs <= scripts, f"not console scripts of pitch_sim_pkg: {sorted(runs - scripts)}"
    for launch in set(re.findall(r"ros2 launch pitch_sim_pkg ([A-Za-z0-9_.]+)", texts)):
        assert (ROOT / "src/pitch_sim_pkg/launch" / launch).is_file(), f"no launch file {launch}"
    entry = (ROOT / "docker/entrypoint.sh")
    assert entry.is_file() and entry.stat().st_mode & 0o111, "docker/entrypoint.sh must be executable"
    assert "/ros2_ws/install/setup.bash" in entry.read_text()


def test_dockerignore_keeps_local_artifacts_out():
    ignored = (ROOT / ".dockerignore").read_text().split()
    for path in (".venv", "ros2_ws/build", "ros2_ws/install", ".git"):
        assert path in ignored


def test_image_serves_the_live_view():
    """pitch-foxglove's package is installed (pinned as in requirements.txt, checked above) and
    its default port is exposed."""
    assert re.search(r"\bfoxglove-sdk==", DOCKERFILE)
    assert re.search(r"^EXPOSE\s+8765\b", DOCKERFILE, re.M)
    assert "foxglove:=true" in (ROOT / "README.md").read_text()
