"""ros2 launch pitch_sim_pkg pitch_sim.launch.py [scenario:=braking|ride] [params_file:=FILE]
                                                [foxglove:=true] [foxglove_host:=H] [foxglove_port:=P]

For Docker users with a full ROS 2 install: the same nodes and the same scenario YAMLs as the
local launcher ``pitch-graph`` (which is what runs here: launch/launch_ros are not installable
from the wheels). Differences: no recorder (start ``pitch-record`` beside it) and no automatic
end-of-run handling beyond the vehicle's own ``end`` parameter (the other nodes are stopped when
the vehicle exits). The scenario YAMLs are passed as they are; for what pitch-graph adds to them
(``--study-road``, the ride's road length, ``--set`` overrides) write the merged file first:

    ros2 run pitch_sim_pkg pitch-graph ride --study-road --write-params /tmp/ride.yaml
    ros2 launch pitch_sim_pkg pitch_sim.launch.py params_file:=/tmp/ride.yaml

As pitch-graph does, a realtime scenario (the vehicle's ``mode`` in the params file, realtime by
default) gets ``PITCH_SIM_DDS_FIFO=1`` in its nodes' environment: the readers' Fast DDS threads
at SCHED_FIFO 1 (docs/NODES.md); a value set in the environment stays.

``foxglove:=true`` also starts pitch-foxglove (the live view: Foxglove app -> Open connection ->
Foxglove WebSocket -> ws://localhost:8765); in Docker pass ``foxglove_host:=0.0.0.0`` and
``-p 8765:8765``.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, OpaqueFunction, RegisterEventHandler
from launch.conditions import IfCondition
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration, PythonExpression
from launch_ros.actions import Node
from pitch_sim_pkg.launcher import launch_env

PACKAGE = "pitch_sim_pkg"
#: (executable, node name) in start order; the vehicle last. Same as pitch-graph's NODE_ORDER.
NODES = (
    ("road_profile_node", "road_profile_node"),
    ("brake_node", "brake_node"),
    ("metrics_node", "metrics_node"),
    ("vehicle_node", "vehicle_node"),
)
#: (executable, node name) of the optional live view (foxglove:=true), started before the graph.
FOXGLOVE = ("foxglove_node", "pitch_foxglove")


def generate_launch_description():
    config = os.path.join(get_package_share_directory(PACKAGE), "config")
    scenario = LaunchConfiguration("scenario")
    default_file = PythonExpression(["'", config, "/' + '", scenario, "' + '.yaml'"])
    actions = [
        DeclareLaunchArgument("scenario", default_value="braking",
                              description="scenario YAML of the package: braking or ride"),
        DeclareLaunchArgument("params_file", default_value=default_file,
                              description="a params file instead of the scenario's"),
        DeclareLaunchArgument("foxglove", default_value="false",
                              description="true: also serve the topics to Foxglove (pitch-foxglove)"),
        DeclareLaunchArgument("foxglove_host", default_value="127.0.0.1",
                              description="pitch-foxglove's listen address (0.0.0.0 in Docker)"),
        DeclareLaunchArgument("foxglove_port", default_value="8765",
                              description="pitch-foxglove's WebSocket port"),
    ]
    actions.append(Node(package=PACKAGE, executable=FOXGLOVE[0], name=FOXGLOVE[1], output="screen",
                        parameters=[{"host": LaunchConfiguration("foxglove_host"),
                                     "port": LaunchConfiguration("foxglove_port")}],
                        condition=IfCondition(LaunchConfiguration("foxglove"))))
    actions.append(OpaqueFunction(function=_graph))
    return LaunchDescription(actions)


def _graph(context):
    """The nodes, once the params file is known (its vehicle mode decides their environment)."""
    params_file = LaunchConfiguration("params_file").perform(context)
    env = launch_env(params_file)
    # As pitch-graph does: the metrics node reports progress, the vehicle drains it at the end.
    extra = {"vehicle_node": {"consumers": "metrics_node"},
             "metrics_node": {"consumer_name": "metrics_node"}}
    nodes = [Node(package=PACKAGE, executable=executable, name=name, output="screen",
                  parameters=[params_file, extra.get(name, {})], additional_env=env)
             for executable, name in NODES]
    # The run ends with the vehicle (at a stop or after its duration): shut the rest down.
    return nodes + [RegisterEventHandler(OnProcessExit(target_action=nodes[-1],
                                                       on_exit=[EmitEvent(event=Shutdown())]))]
