"""ament_python package of pitch_sim: physics core, nodes and command-line tools."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "pitch_sim_pkg"

# ROS nodes keep ROS-style snake_case names (`ros2 run pitch_sim_pkg vehicle_node`);
# user-facing tools are dashed commands (`pitch-study tables`).
CONSOLE_SCRIPTS = [
    "vehicle_node = pitch_sim_pkg.nodes.vehicle_node:main",
    "road_profile_node = pitch_sim_pkg.nodes.road_profile_node:main",
    "brake_node = pitch_sim_pkg.nodes.brake_node:main",
    "metrics_node = pitch_sim_pkg.nodes.metrics_node:main",
    "recorder_node = pitch_sim_pkg.nodes.recorder_node:main",
    "replay_node = pitch_sim_pkg.nodes.replay_node:main",
    "foxglove_node = pitch_sim_pkg.nodes.foxglove_node:main",
    "smoke_talker = pitch_sim_pkg.nodes.smoke:talker_main",
    "smoke_listener = pitch_sim_pkg.nodes.smoke:listener_main",
    "pitch-record = pitch_sim_pkg.nodes.recorder_node:main",
    "pitch-replay = pitch_sim_pkg.nodes.replay_node:main",
    "pitch-foxglove = pitch_sim_pkg.nodes.foxglove_node:main",
    "pitch-graph = pitch_sim_pkg.launcher:main",
    "pitch-study = pitch_sim_pkg.cli.study:main",
    "pitch-tables = pitch_sim_pkg.cli.tables:main",
]

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
    ],
    package_data={"pitch_sim_pkg": ["data/*.yaml", "nodes/*.xml"]},
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="pitch_sim developers",
    maintainer_email="pitch-sim@example.com",
    description="Real-time pitch-dynamics simulator of a two-axle heavy truck.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={"console_scripts": CONSOLE_SCRIPTS},
)
