"""Stock ROS 2 nodes for the tests and benchmarks, written with rclpy alone: they run in a
virtual environment of their own with the ROS 2 wheels from PyPI (``ros-rclpy`` for Kilted,
``ros-jazzy-rclpy`` for Jazzy) on ``rmw_fastrtps_cpp``, never with rownav imported.

    python rclpy_nodes.py robot --frames FILE.npz --seconds S [--qos sensor|reliable] [--stamped] --log FILE
        a robot: publishes a camera (rgb8, bgr8 or jpeg), depth (16UC1 or 32FC1), CameraInfo,
        Odometry and Imu at 10 Hz, the frames (rgb, depth) played from FILE in a loop; logs
        every command it hears on /cmd_vel (Twist or TwistStamped) as JSON lines {t, v, w,
        stamp}, and what comes on /diagnostics and /rownav/planned_path as {topic, t, ...}.
        SIGUSR1 stops its camera (odometry goes on); SIGUSR2 publishes true on /rownav/estop.
    python rclpy_nodes.py listen --seconds S [--qos sensor|reliable] --drive V,W --log FILE
        a listener: counts what arrives on each sensor topic (rate and first arrival) and
        publishes /cmd_vel at 20 Hz (reliable or best effort); writes a JSON summary
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np
import rclpy
from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import CameraInfo, CompressedImage, Image, Imu


def qos(kind: str, depth: int = 5) -> QoSProfile:
    if kind == "sensor":
        return qos_profile_sensor_data  # best effort, depth 5
    return QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=depth)


def camera_messages(stamp, rgb: np.ndarray, depth: np.ndarray, encoding: str, depth_encoding: str):
    """One frame as the camera driver would send it: the image (or its JPEG), aligned depth and
    CameraInfo."""
    import cv2

    H, W = rgb.shape[:2]
    fx = 0.5 * W / math.tan(math.radians(69.0) / 2)
    fy = 0.5 * H / math.tan(math.radians(42.0) / 2)
    if encoding == "jpeg":
        img = CompressedImage()
        img.header.stamp, img.header.frame_id, img.format = stamp, "camera", "jpeg"
        img.data = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))[1].tobytes()
    else:
        img = Image()
        img.header.stamp, img.header.frame_id = stamp, "camera"
        img.height, img.width, img.encoding, img.step = H, W, encoding, 3 * W
        img.data = (rgb if encoding == "rgb8" else rgb[..., ::-1]).tobytes()
    d = Image()
    d.header.stamp, d.height, d.width = stamp, H, W
    metres = np.nan_to_num(depth, nan=0.0)
    if depth_encoding == "16UC1":
        d.encoding, d.step, d.data = "16UC1", 2 * W, np.clip(metres * 1000, 0, 65535).astype(np.uint16).tobytes()
    else:
        d.encoding, d.step, d.data = "32FC1", 4 * W, depth.astype(np.float32).tobytes()
    info = CameraInfo()
    info.header.stamp, info.height, info.width = stamp, H, W
    info.k = [fx, 0.0, (W - 1) / 2, 0.0, fy, (H - 1) / 2, 0.0, 0.0, 1.0]
    return img, d, info


def motion_messages(stamp, pose: list[float], cmd: list[float]):
    """Odometry and IMU of a robot that does what it was last told."""
    o = Odometry()
    o.header.stamp, o.header.frame_id, o.child_frame_id = stamp, "odom", "base_link"
    o.pose.pose.position.x, o.pose.pose.position.y = pose[0], pose[1]
    o.pose.pose.orientation.z, o.pose.pose.orientation.w = math.sin(pose[2] / 2), math.cos(pose[2] / 2)
    o.twist.twist.linear.x, o.twist.twist.angular.z = cmd[0], cmd[1]
    imu = Imu()
    imu.header.stamp = stamp
    imu.orientation.z, imu.orientation.w = math.sin(pose[2] / 2), math.cos(pose[2] / 2)
    imu.angular_velocity.z = cmd[1]
    return o, imu


def robot(args) -> int:
    import signal

    from diagnostic_msgs.msg import DiagnosticArray
    from nav_msgs.msg import Path
    from std_msgs.msg import Bool

    frames = np.load(args.frames)
    rgbs, depths = frames["rgb"], frames["depth"]
    rclpy.init()
    node = rclpy.create_node("stock_robot")
    q = qos(args.qos)
    pubs = (
        node.create_publisher(CompressedImage if args.encoding == "jpeg" else Image, args.camera_topic, q),
        node.create_publisher(Image, "/camera/aligned_depth_to_color/image_raw", q),
        node.create_publisher(CameraInfo, "/camera/color/camera_info", q),
    )
    pub_odom, pub_imu = node.create_publisher(Odometry, "/odom", q), node.create_publisher(Imu, "/imu/data", q)
    pub_estop = node.create_publisher(Bool, "/rownav/estop", qos("reliable", 10))
    log = open(args.log, "w")  # noqa: SIM115
    pose, cmd, flags = [0.0, 0.0, 0.0], [0.0, 0.0], {"camera": True, "estop": False}
    signal.signal(signal.SIGUSR1, lambda *_: flags.update(camera=False))
    signal.signal(signal.SIGUSR2, lambda *_: flags.update(estop=True))

    def write(rec: dict) -> None:
        log.write(json.dumps(rec) + "\n")
        log.flush()

    def on_cmd(msg) -> None:
        twist = msg.twist if isinstance(msg, TwistStamped) else msg
        cmd[:] = [twist.linear.x, twist.angular.z]
        rec = {"topic": "/cmd_vel", "t": time.time(), "v": twist.linear.x, "w": twist.angular.z}
        if isinstance(msg, TwistStamped):
            rec["stamp"] = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        write(rec)

    def on_diagnostics(msg) -> None:
        names = [s.name for s in msg.status]
        mode = next((kv.value for s in msg.status if s.name == "rownav: navigator" for kv in s.values if kv.key == "mode"), None)
        write({"topic": "/diagnostics", "t": time.time(), "names": names, "mode": mode})

    node.create_subscription(TwistStamped if args.stamped else Twist, "/cmd_vel", on_cmd, qos("sensor", 10))  # takes either kind of writer
    node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, qos("reliable", 10))
    node.create_subscription(Path, "/rownav/planned_path", lambda m: write({"topic": "/rownav/planned_path", "t": time.time(),
                                                                             "poses": len(m.poses)}), qos("reliable", 1))  # fmt: skip
    t0, n = time.time(), [0]

    def publish() -> None:
        stamp = node.get_clock().now().to_msg()
        if flags["camera"]:
            i = n[0] % len(rgbs)
            for pub, msg in zip(pubs, camera_messages(stamp, rgbs[i], depths[i], args.encoding, args.depth)):
                pub.publish(msg)
            n[0] += 1
        if flags["estop"]:
            flags["estop"] = False
            m = Bool()
            m.data = True
            pub_estop.publish(m)
        pose[2] += cmd[1] * 0.1
        pose[0] += cmd[0] * 0.1 * math.cos(pose[2])
        pose[1] += cmd[0] * 0.1 * math.sin(pose[2])
        for pub, msg in zip((pub_odom, pub_imu), motion_messages(stamp, pose, cmd)):
            pub.publish(msg)

    node.create_timer(0.1, publish)
    print("stock robot up", flush=True)
    while rclpy.ok() and time.time() - t0 < args.seconds:
        rclpy.spin_once(node, timeout_sec=0.05)
    log.close()
    node.destroy_node()
    rclpy.shutdown()
    return 0


TOPICS = {
    "color": ("/camera/color/image_raw", Image),
    "depth": ("/camera/aligned_depth_to_color/image_raw", Image),
    "camera_info": ("/camera/color/camera_info", CameraInfo),
    "odom": ("/odom", Odometry),
    "imu": ("/imu/data", Imu),
}


def listen(args) -> int:
    rclpy.init()
    node = rclpy.create_node("stock_listener")
    q = qos(args.qos)
    seen: dict[str, list[float]] = {k: [] for k in TOPICS}

    def on(name):
        return lambda msg: seen[name].append(time.time())

    for name, (topic, typ) in TOPICS.items():
        node.create_subscription(typ, topic, on(name), q)
    pub = node.create_publisher(Twist, "/cmd_vel", qos(args.cmd_qos, 10))
    v, w = (float(x) for x in args.drive.split(","))

    def drive() -> None:
        t = Twist()
        t.linear.x, t.angular.z = v, w
        pub.publish(t)

    node.create_timer(0.05, drive)
    print("stock listener up", flush=True)
    t0 = time.time()
    while rclpy.ok() and time.time() - t0 < args.seconds:
        rclpy.spin_once(node, timeout_sec=0.05)
    out = {}
    for name, ts in seen.items():
        late = [t for t in ts if t - t0 > args.seconds / 2]  # the second half: discovery is long done
        rate = (len(late) - 1) / (late[-1] - late[0]) if len(late) > 1 else 0.0
        out[name] = {"count": len(ts), "first_s": round(ts[0] - t0, 3) if ts else None, "rate_hz": round(rate, 2)}
    with open(args.log, "w") as fh:
        json.dump(out, fh)
    node.destroy_node()
    rclpy.shutdown()
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="node", required=True)
    r = sub.add_parser("robot")
    r.add_argument("--frames", required=True, help="an .npz with rgb (N,H,W,3) uint8 and depth (N,H,W) float32 metres")
    r.add_argument("--seconds", type=float, default=30.0)
    r.add_argument("--qos", choices=("sensor", "reliable"), default="sensor")
    r.add_argument("--encoding", choices=("rgb8", "bgr8", "jpeg"), default="rgb8")
    r.add_argument("--camera-topic", default="/camera/color/image_raw")
    r.add_argument("--depth", choices=("16UC1", "32FC1"), default="16UC1")
    r.add_argument("--stamped", action="store_true", help="listen for TwistStamped on /cmd_vel")
    r.add_argument("--log", required=True)
    lsn = sub.add_parser("listen")
    lsn.add_argument("--seconds", type=float, default=10.0)
    lsn.add_argument("--qos", choices=("sensor", "reliable"), default="sensor")
    lsn.add_argument("--cmd-qos", choices=("sensor", "reliable"), default="reliable")
    lsn.add_argument("--drive", default="0.2,0.0")
    lsn.add_argument("--log", required=True)
    args = ap.parse_args()
    return robot(args) if args.node == "robot" else listen(args)


if __name__ == "__main__":
    sys.exit(main())
