"""Simulator drives written as the bags a robot records (``rownav sim record-bag``)."""

from __future__ import annotations

from navigator.core.messages import Start


class _RecordedOdometry:
    """The odometry reading the navigator used at each step, kept for the bag (reading the
    simulated IMU again would draw from its noise and change the run)."""

    def __init__(self, inner) -> None:
        self.inner = inner
        self.last = None

    def read(self):
        self.last = self.inner.read()
        return self.last


def record_sim_bag(field: str, seed: int, seconds: float, out, profile, corner: str = "S1", fps: float = 10.0, progress=None) -> dict:
    """Drive the simulator with the in-process navigator (lock-step, faster than real time) and
    write what a ROS 2 robot would have recorded, on the profile's topics: every camera frame
    (colour, aligned depth, CameraInfo), odometry, IMU and true pose, and the command
    the navigator sent (so a replay can be checked against it). Stamps are simulated seconds."""
    from navigator.robot.ros2 import msgs
    from navigator.robot.ros2.bag import BagWriter
    from navigator.robot.ros2.sim_node import camera_info_message, depth_message, image_message, imu_message, odometry_message
    from navigator.runtime.session import sim_session

    session = sim_session(field, seed, corner, fps=fps, always_capture=True)
    nav = session.navigator
    odo = _RecordedOdometry(nav.robot.odometry)
    nav.robot.odometry = odo
    world = session.world
    k = nav.robot.camera.intrinsics
    t = profile.topics
    bag = BagWriter(out)
    nav.submit(Start(source="record-bag"))
    steps = int(round(seconds * fps))
    try:
        for i in range(steps):
            state = nav.step()
            frame, r = nav.last_frame, odo.last
            stamp = frame.stamp if frame is not None else state.t
            if frame is not None:
                bag.write(t.color.topic, "sensor_msgs/msg/Image", stamp, image_message(frame.rgb, stamp))
                if t.depth is not None and frame.depth is not None:
                    bag.write(t.depth.topic, "sensor_msgs/msg/Image", stamp, depth_message(frame.depth, stamp, profile.depth_encoding))
                if t.camera_info is not None:
                    bag.write(t.camera_info.topic, "sensor_msgs/msg/CameraInfo", stamp, camera_info_message(k, stamp))
            bag.write(t.odom.topic, "nav_msgs/msg/Odometry", r.stamp, odometry_message(r.pose, r.linear, r.angular, r.stamp))
            if t.imu is not None:
                bag.write(t.imu.topic, "sensor_msgs/msg/Imu", r.stamp, imu_message(r.imu_yaw, r.angular, r.stamp))
            if t.ground_truth is not None:
                p = world.robot.pose
                bag.write(
                    t.ground_truth.topic,
                    "nav_msgs/msg/Odometry",
                    stamp,
                    odometry_message(p, world.robot.linear, world.robot.angular, stamp, "field"),
                )
            cmd = msgs.Twist(linear=msgs.Vector3(x=state.cmd.v), angular=msgs.Vector3(z=state.cmd.w))
            bag.write(t.cmd_vel.topic, "geometry_msgs/msg/Twist", stamp, cmd)
            if progress is not None:
                progress(i + 1, steps)
            nav.robot.link.advance(nav.config.period)
    finally:
        bag.close()
    return {"frames": steps, "messages": bag.count, "rows_done": nav.rows_done, "mode": nav.mode.value}
