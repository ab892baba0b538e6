"""Launch the three nodes as separate processes (for ROS installations with `ros2 launch`).

    ros2 launch affordance_predictor affordance_predictor.launch.py models_dir:=/path scene_file:=/path
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    args = [DeclareLaunchArgument(name, default_value="", description=text) for name, text in (
        ("models_dir", "folder with the model weights (empty: shipped)"),
        ("scene_file", "scene file (empty: the shipped default room)"))]
    params = [{"models_dir": LaunchConfiguration("models_dir"), "scene_file": LaunchConfiguration("scene_file"),
               "use_sim_time": False}]
    nodes = [Node(package="affordance_predictor", executable=exe, name=exe, parameters=params, output="screen")
             for exe in ("place_node", "grasp_node", "predictor_node")]
    return LaunchDescription(args + nodes)
