"""Starts the dcm_walking node (and, with mock:=true, the mock CoM estimator) with the
package's parameter file.

    ros2 launch dcm_walking dcm_walking.launch.py [params_file:=FILE] [mock:=true]
        [robot_description_file:=URDF] [robot_config_file:=YAML]

With robot_description_file (e.g. the package's config/robot/biped.urdf) the node takes the
mass, the sole rectangle, the initial stance and vrp_height from the URDF, with the robot
configuration robot_config_file (foot links, nominal joints; default config/robot/biped.yaml);
parameters set explicitly in params_file still win. Empty (the default): the parameters
describe the robot.
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue


def generate_launch_description():
    share = get_package_share_directory("dcm_walking")
    default_params = os.path.join(share, "config", "dcm_walking.yaml")
    default_robot_config = os.path.join(share, "config", "robot", "biped.yaml")
    params_file = LaunchConfiguration("params_file")
    mock = LaunchConfiguration("mock")
    robot = {
        # As strings, so that an empty value stays '' (not YAML null).
        "robot_description_file": ParameterValue(
            LaunchConfiguration("robot_description_file"), value_type=str),
        "robot_config_file": ParameterValue(
            LaunchConfiguration("robot_config_file"), value_type=str),
    }
    return LaunchDescription([
        DeclareLaunchArgument("params_file", default_value=default_params,
                              description="ROS 2 parameter file for both nodes"),
        DeclareLaunchArgument("mock", default_value="false",
                              description="also start mock_estimator (closes the loop)"),
        DeclareLaunchArgument(
            "robot_description_file", default_value="",
            description="URDF of the robot, e.g. "
                        + os.path.join(share, "config", "robot", "biped.urdf")
                        + " (empty: the parameters describe the robot)"),
        DeclareLaunchArgument(
            "robot_config_file", default_value=default_robot_config,
            description="robot configuration for the URDF (foot links, nominal joints)"),
        Node(package="dcm_walking", executable="dcm_walking_node", name="dcm_walking",
             parameters=[params_file, robot], output="screen", emulate_tty=True),
        Node(package="dcm_walking", executable="mock_estimator", name="mock_estimator",
             parameters=[params_file], output="screen", emulate_tty=True,
             condition=IfCondition(mock)),
    ])
