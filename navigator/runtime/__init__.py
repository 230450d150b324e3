"""The navigator at run time: the step loop, its modes, the fused pose, the sensor checks, the
state it reports, and the sessions that put it on a robot."""
