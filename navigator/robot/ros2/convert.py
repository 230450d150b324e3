"""ROS messages <-> rownav's own types: pure functions, no DDS. They read fields by their ROS
names, so they take the IDL structs off the wire and the messages ``rosbags`` reads alike."""

from __future__ import annotations

import math

import cv2
import numpy as np

from navigator.core.geometry import CameraIntrinsics
from navigator.robot.protocols import OdometryReading, Pose2D, VelocityCommand


class MessageError(ValueError):
    """A message that cannot be read (unknown encoding, wrong size): one line naming why."""


COLOUR_ENCODINGS = ("rgb8", "bgr8", "rgba8", "bgra8", "mono8")
DEPTH_ENCODINGS = ("16UC1", "mono16", "32FC1")


def stamp_seconds(header) -> float:
    s = header.stamp
    return float(s.sec) + float(s.nanosec) * 1e-9


def stamp_parts(t: float) -> tuple[int, int]:
    """Seconds as (sec, nanosec), nanosec in [0, 1e9)."""
    ns = int(round(t * 1e9))
    return ns // 1_000_000_000, ns % 1_000_000_000


def _buffer(data) -> np.ndarray:
    return data if isinstance(data, np.ndarray) else np.frombuffer(bytes(data) if isinstance(data, list) else data, np.uint8)


def image_rgb(msg) -> np.ndarray:
    """A ``sensor_msgs/Image`` (rgb8, bgr8, rgba8, bgra8, mono8) -> (H, W, 3) uint8 RGB."""
    enc = msg.encoding.lower()
    channels = {"rgb8": 3, "bgr8": 3, "rgba8": 4, "bgra8": 4, "mono8": 1}.get(enc)
    if channels is None:
        raise MessageError(f"colour image encoding {msg.encoding!r} is not one of {', '.join(COLOUR_ENCODINGS)}")
    h, w, step = int(msg.height), int(msg.width), int(msg.step) or int(msg.width) * channels
    buf = _buffer(msg.data)
    if h <= 0 or w <= 0 or step < w * channels or buf.size < h * step:
        raise MessageError(f"colour image of {buf.size} bytes does not hold {w}x{h} {msg.encoding} (step {step})")
    img = buf[: h * step].reshape(h, step)[:, : w * channels].reshape(h, w, channels)
    if enc == "rgb8":
        return np.ascontiguousarray(img)
    if enc == "bgr8":
        return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
    if enc == "rgba8":
        return cv2.cvtColor(img, cv2.COLOR_RGBA2RGB)
    if enc == "bgra8":
        return cv2.cvtColor(img, cv2.COLOR_BGRA2RGB)
    return cv2.cvtColor(img[:, :, 0], cv2.COLOR_GRAY2RGB)


def compressed_rgb(msg) -> np.ndarray:
    """A ``sensor_msgs/CompressedImage`` (jpeg or png) -> RGB."""
    fmt = msg.format.lower()
    if "jpeg" not in fmt and "jpg" not in fmt and "png" not in fmt:
        raise MessageError(f"compressed image format {msg.format!r} is not jpeg or png")
    bgr = cv2.imdecode(_buffer(msg.data), cv2.IMREAD_COLOR)
    if bgr is None:
        raise MessageError(f"compressed image ({len(msg.data)} bytes, {msg.format}) does not decode")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def depth_metres(msg, expected: str = "auto") -> np.ndarray:
    """An aligned depth ``sensor_msgs/Image``: 16UC1 millimetres or 32FC1 metres -> float32
    metres, NaN where there is no return (0 or not finite)."""
    enc = msg.encoding.upper() if msg.encoding.lower() != "mono16" else "16UC1"
    if expected != "auto" and enc != expected:
        raise MessageError(f"depth encoding {msg.encoding!r}, the profile expects {expected}")
    h, w = int(msg.height), int(msg.width)
    buf = _buffer(msg.data)
    if enc == "16UC1":
        size, dtype = 2, np.dtype("<u2") if not msg.is_bigendian else np.dtype(">u2")
    elif enc == "32FC1":
        size, dtype = 4, np.dtype("<f4") if not msg.is_bigendian else np.dtype(">f4")
    else:
        raise MessageError(f"depth encoding {msg.encoding!r} is not one of {', '.join(DEPTH_ENCODINGS)}")
    step = int(msg.step) or w * size
    if h <= 0 or w <= 0 or step < w * size or buf.size < h * step:
        raise MessageError(f"depth image of {buf.size} bytes does not hold {w}x{h} {msg.encoding} (step {step})")
    rows = buf[: h * step].reshape(h, step)[:, : w * size]
    d = np.ascontiguousarray(rows).view(dtype).reshape(h, w).astype(np.float32)
    if enc == "16UC1":
        d *= 0.001
    d[~np.isfinite(d) | (d <= 0)] = np.nan
    return d


def intrinsics_of(info) -> CameraIntrinsics:
    """``sensor_msgs/CameraInfo`` -> pinhole intrinsics (K; distortion is not undone)."""
    k = [float(v) for v in info.k]
    if int(info.width) <= 0 or int(info.height) <= 0 or k[0] <= 0 or k[4] <= 0:
        raise MessageError(f"camera info without a usable K ({info.width}x{info.height}, fx {k[0]}, fy {k[4]})")
    return CameraIntrinsics(int(info.width), int(info.height), k[0], k[4], k[2], k[5])


def yaw_of(q) -> float:
    """Heading (rad) of a quaternion, about z."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def quaternion_parts(yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation by ``yaw`` about z."""
    return 0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)


def odometry_reading(odom, imu=None) -> OdometryReading:
    """``nav_msgs/Odometry`` (and, where fitted, ``sensor_msgs/Imu``) -> an odometry reading."""
    p, q = odom.pose.pose.position, odom.pose.pose.orientation
    t = odom.twist.twist
    imu_yaw = None
    if imu is not None:
        o = imu.orientation
        if abs(o.x) + abs(o.y) + abs(o.z) + abs(o.w) > 0 and float(imu.orientation_covariance[0]) >= 0:
            imu_yaw = yaw_of(o)  # covariance[0] = -1: the IMU gives no orientation (REP 145)
    return OdometryReading(
        stamp_seconds(odom.header), Pose2D(float(p.x), float(p.y), yaw_of(q)), float(t.linear.x), float(t.angular.z), imu_yaw
    )


def command_of(twist) -> VelocityCommand:
    """``geometry_msgs/Twist`` -> a velocity command."""
    return VelocityCommand(float(twist.linear.x), float(twist.angular.z))
