"""What the arm is: a Pinocchio-backed `Robot` and the named robots."""

from impedance_synth.robots.named import (EXAMPLE_ROBOTS, STANDARD_GRAVITY, example_robot, example_robot_data_path, from_urdf, iiwa14,
                    panda, planar_2link)
from impedance_synth.robots.robot import Robot

__all__ = ["Robot", "planar_2link", "panda", "iiwa14", "from_urdf", "example_robot_data_path", "example_robot",
           "EXAMPLE_ROBOTS", "STANDARD_GRAVITY"]
