"""Starts the dcm_walking node (and, with mock:=true, the mock CoM estimator) with the
package's parameter file.

    ros2 launch dcm_walking dcm_walking.launch.py [params_file:=FILE] [mock:=true]
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    default_params = os.path.join(
        get_package_share_directory("dcm_walking"), "config", "dcm_walking.yaml")
    params_file = LaunchConfiguration("params_file")
    mock = LaunchConfiguration("mock")
    return LaunchDescription([
        DeclareLaunchArgument("params_file", default_value=default_params,
                              description="ROS 2 parameter file for both nodes"),
        DeclareLaunchArgument("mock", default_value="false",
                              description="also start mock_estimator (closes the loop)"),
        Node(package="dcm_walking", executable="dcm_walking_node", name="dcm_walking",
             parameters=[params_file], output="screen", emulate_tty=True),
        Node(package="dcm_walking", executable="mock_estimator", name="mock_estimator",
             parameters=[params_file], output="screen", emulate_tty=True,
             condition=IfCondition(mock)),
    ])
