"""What the arm is: a Pinocchio-backed `Robot` and the named robots."""

from impedance_synth.robots.named import (EXAMPLE_ROBOTS, STANDARD_GRAVITY, ExampleArm, example_robot, example_robot_arm,
                                          example_robot_data_path, from_urdf, iiwa14, panda, planar_2link)
from impedance_synth.robots.robot import Robot, angle_model

__all__ = ["Robot", "angle_model", "planar_2link", "panda", "iiwa14", "from_urdf", "example_robot_data_path",
           "example_robot", "example_robot_arm", "ExampleArm", "EXAMPLE_ROBOTS", "STANDARD_GRAVITY"]
