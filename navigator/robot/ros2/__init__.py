"""The ROS 2 robot: the robot protocols over DDS (``bridge``), robot profiles (``profile``), the
ROS message types under their DDS names (``msgs``), rosbag2 files (``bag``) and the simulator
as a ROS 2 robot (``sim_node``). Needs ``cyclonedds`` (its wheel carries the C library: no ROS
installation) and, for bags, ``rosbags``."""
