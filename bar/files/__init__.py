"""Reading a file a person wrote: YAML with the position of every key, schema errors as
located problems.

The first stage of every load (the robot file, a ROS 2 parameter file, a statechart, a
policy's deploy.yaml). It sits below every package that reads a file (policy, modes,
config), so none of them imports another to read YAML.
"""

from bar.files.regular import read_regular_file, regular_file_problem

__all__ = ["read_regular_file", "regular_file_problem"]
