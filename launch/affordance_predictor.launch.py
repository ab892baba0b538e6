"""Launch the affordance predictor: by default the one-process suite, or the three nodes apart.

    ros2 launch affordance_predictor affordance_predictor.launch.py
    ros2 launch affordance_predictor affordance_predictor.launch.py use_sim_time:=true namespace:=person1
    ros2 launch affordance_predictor affordance_predictor.launch.py layout:=nodes params_file:=/path/my.yaml

Arguments (``ros2 launch ... --show-args``): ``use_sim_time``, ``params_file`` (default: the
installed ``config/affordance_predictor.yaml``), ``namespace`` (applies to every topic but
``/diagnostics`` and ``/clock``), ``models_dir``, ``scene_file`` and ``layout`` (``suite``: the three
nodes in one process, sharing one decoded mocap stream, the faster layout; ``nodes``: three
processes). Values given here override the parameter file.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution, PythonExpression
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

PACKAGE = "affordance_predictor"
LAYOUTS = ("suite", "nodes")
NODES = ("place_node", "grasp_node", "predictor_node")


def generate_launch_description():
    args = [
        DeclareLaunchArgument("use_sim_time", default_value="false", choices=["true", "false"],
                              description="follow /clock (a replayed bag) instead of the wall clock"),
        DeclareLaunchArgument("params_file",
                              default_value=PathJoinSubstitution([FindPackageShare(PACKAGE), "config",
                                                                  "affordance_predictor.yaml"]),
                              description="node parameter file (default: the installed defaults)"),
        DeclareLaunchArgument("namespace", default_value="", description="namespace of the nodes and their topics"),
        DeclareLaunchArgument("models_dir", default_value="", description="folder with the model weights "
                                                                          "(empty: the shipped weights)"),
        DeclareLaunchArgument("scene_file", default_value="", description="scene file (empty: the shipped room)"),
        DeclareLaunchArgument("layout", default_value="suite", choices=list(LAYOUTS),
                              description="suite: one process (default, faster); nodes: three processes"),
    ]
    # The launch arguments override the parameter file; written for every node of a process
    # (no node name), so that they reach all three nodes of the suite.
    overrides = {"use_sim_time": ParameterValue(LaunchConfiguration("use_sim_time"), value_type=bool),
                 "models_dir": ParameterValue(LaunchConfiguration("models_dir"), value_type=str),
                 "scene_file": ParameterValue(LaunchConfiguration("scene_file"), value_type=str)}
    params = [LaunchConfiguration("params_file"), overrides]

    def layout_is(name):
        return IfCondition(PythonExpression(["'", LaunchConfiguration("layout"), f"' == '{name}'"]))

    # The suite keeps its nodes' own names (a name here would rename all three).
    suite = Node(package=PACKAGE, executable="affordance_suite", namespace=LaunchConfiguration("namespace"),
                 parameters=params, output="screen", condition=layout_is("suite"))
    nodes = [Node(package=PACKAGE, executable=exe, name=exe, namespace=LaunchConfiguration("namespace"),
                  parameters=params, output="screen", condition=layout_is("nodes")) for exe in NODES]
    return LaunchDescription(args + [suite] + nodes)
