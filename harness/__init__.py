"""rownav's own processes for the tests and the benchmarks: ``rownav serve`` on loopback, the
simulated robot as a ROS 2 node, and a DDS domain of their own. Not part of the installed package."""
