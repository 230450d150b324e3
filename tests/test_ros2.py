"""The ROS 2 bridge without a robot: message layout against ROS 2 Humble's, conversions,
profiles, the DDS configuration, and the bridge's drive and camera on loopback DDS."""

from __future__ import annotations

import math
import subprocess
import sys
import time

import cv2
import numpy as np
import pytest

from harness.ros2 import ROOT, CommandLog, own_domain
from navigator.core.geometry import CameraIntrinsics
from navigator.robot.protocols import Pose2D, VelocityCommand
from navigator.robot.ros2 import convert, dds, msgs
from navigator.robot.ros2.profile import ProfileError, load_profile
from navigator.robot.ros2.sim_node import camera_info_message, depth_message, image_message, imu_message, odometry_message


# -- the wire ------------------------------------------------------------------------------------
def _examples():
    k = CameraIntrinsics.from_fov(64, 48, 69, 42)
    rgb = np.arange(48 * 64 * 3, dtype=np.uint8).reshape(48, 64, 3)
    stamped = msgs.TwistStamped(header=msgs.Header(msgs.Time(3, 5), "base_link"), twist=msgs.Twist(msgs.Vector3(0.4), msgs.Vector3(z=-0.2)))
    ok, jpg = cv2.imencode(".jpg", rgb)
    return [
        (image_message(rgb, 12.25), "sensor_msgs/msg/Image"),
        (depth_message(np.full((48, 64), 1.5, np.float32), 1.0, "16UC1"), "sensor_msgs/msg/Image"),
        (
            msgs.CompressedImage(header=msgs.Header(msgs.Time(1, 0), "cam"), format="jpeg", data=jpg.tobytes()),
            "sensor_msgs/msg/CompressedImage",
        ),
        (camera_info_message(k, 2.5), "sensor_msgs/msg/CameraInfo"),
        (odometry_message(Pose2D(1.0, -2.0, 0.7), 0.3, 0.1, 5.0), "nav_msgs/msg/Odometry"),
        (imu_message(0.3, 0.05, 5.0), "sensor_msgs/msg/Imu"),
        (msgs.Twist(msgs.Vector3(0.5), msgs.Vector3(z=0.25)), "geometry_msgs/msg/Twist"),
        (stamped, "geometry_msgs/msg/TwistStamped"),
    ]


def test_messages_serialise_byte_for_byte_as_ros2_humble():
    """The IDL structs are ROS 2's own layout: rosbags' Humble definitions read our bytes and
    write exactly the same bytes back."""
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    for msg, ros_type in _examples():
        raw = msg.serialize()
        assert raw[:4] == b"\x00\x01\x00\x00"  # CDR, little endian, as ROS 2 sends
        assert ts.serialize_cdr(ts.deserialize_cdr(raw, ros_type), ros_type) == raw, ros_type
        assert msgs.BY_ROS_NAME[ros_type].deserialize(raw) == msg


def test_dds_names_are_ros2_names():
    assert msgs.Image.__idl_typename__ == "sensor_msgs::msg::dds_::Image_"
    assert msgs.Odometry.__idl_typename__ == "nav_msgs::msg::dds_::Odometry_"
    assert msgs.Twist.__idl_typename__ == "geometry_msgs::msg::dds_::Twist_"
    assert dds.dds_topic_name("/camera/color/image_raw") == "rt/camera/color/image_raw"


def test_loopback_configuration_and_its_overrides(monkeypatch):
    monkeypatch.delenv("CYCLONEDDS_URI", raising=False)
    xml = dds.dds_config()
    assert '<NetworkInterface name="lo"/>' in xml and "<AllowMulticast>false</AllowMulticast>" in xml
    assert '<Peer address="127.0.0.1"/>' in xml and "<ParticipantIndex>auto</ParticipantIndex>" in xml
    assert '<NetworkInterface name="eth7"/>' in dds.dds_config("eth7")
    ignore = "<IgnoreTypeInformation>1.15</IgnoreTypeInformation>"  # Fast DDS's type objects: matched by name
    assert ignore in xml and ignore in dds.dds_config("eth7")
    monkeypatch.setenv("CYCLONEDDS_URI", "file:///etc/cyclone.xml")
    # the user's own configuration decides, as for every ROS 2 node, with the fragment after it
    assert dds.dds_config() == dds.dds_config("eth7") == f"file:///etc/cyclone.xml,{dds.COMPATIBILITY_CONFIG}"
    assert ignore in dds.COMPATIBILITY_CONFIG
    monkeypatch.setenv("ROWNAV_KEEP_TYPE_INFORMATION", "1")
    assert dds.dds_config() == "file:///etc/cyclone.xml"  # opted out


# -- conversions ----------------------------------------------------------------------------------
def test_colour_encodings_and_padded_rows():
    rgb = np.random.default_rng(0).integers(0, 255, (5, 7, 3), dtype=np.uint8)
    m = image_message(rgb, 0.0)
    assert np.array_equal(convert.image_rgb(m), rgb)
    bgr = np.ascontiguousarray(rgb[:, :, ::-1])
    padded = np.zeros((5, 7 * 3 + 3), np.uint8)
    padded[:, :21] = bgr.reshape(5, 21)
    m2 = msgs.Image(height=5, width=7, encoding="bgr8", step=24, data=padded.tobytes())
    assert np.array_equal(convert.image_rgb(m2), rgb)
    mono = msgs.Image(height=5, width=7, encoding="mono8", step=7, data=rgb[:, :, 0].tobytes())
    assert convert.image_rgb(mono).shape == (5, 7, 3)
    with pytest.raises(convert.MessageError, match="yuv422"):
        convert.image_rgb(msgs.Image(height=5, width=7, encoding="yuv422", step=14, data=bytes(70)))
    with pytest.raises(convert.MessageError, match="does not hold"):
        convert.image_rgb(msgs.Image(height=5, width=7, encoding="rgb8", step=21, data=bytes(50)))


def test_compressed_and_depth():
    rgb = np.full((16, 16, 3), (200, 40, 10), np.uint8)
    ok, jpg = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    out = convert.compressed_rgb(msgs.CompressedImage(format="rgb8; jpeg compressed bgr8", data=jpg.tobytes()))
    assert np.abs(out.astype(int) - rgb).max() < 8
    with pytest.raises(convert.MessageError):
        convert.compressed_rgb(msgs.CompressedImage(format="jpeg", data=b"not a jpeg"))
    depth = np.array([[1.234, np.nan], [0.5, 7.0]], np.float32)
    mm = convert.depth_metres(depth_message(depth, 0.0, "16UC1"))
    assert mm[0, 0] == pytest.approx(1.234, abs=1e-3) and math.isnan(mm[0, 1]) and mm[1, 1] == pytest.approx(7.0)
    m = convert.depth_metres(depth_message(depth, 0.0, "32FC1"))
    assert m[0, 0] == pytest.approx(1.234) and math.isnan(m[0, 1])
    with pytest.raises(convert.MessageError, match="profile expects 16UC1"):
        convert.depth_metres(depth_message(depth, 0.0, "32FC1"), expected="16UC1")


def test_camera_info_odometry_and_imu():
    k = CameraIntrinsics(640, 480, 600.0, 610.0, 320.5, 240.5)
    assert convert.intrinsics_of(camera_info_message(k, 0.0)) == k
    with pytest.raises(convert.MessageError):
        convert.intrinsics_of(msgs.CameraInfo())
    for yaw in (-3.0, -0.5, 0.0, 1.2, 3.1):
        assert convert.yaw_of(msgs.Quaternion(*convert.quaternion_parts(yaw))) == pytest.approx(yaw)
    r = convert.odometry_reading(odometry_message(Pose2D(1, 2, 0.5), 0.3, -0.1, 7.25), imu_message(0.4, 0.0, 7.25))
    assert (r.stamp, r.pose.x, r.pose.y, r.linear, r.angular) == (7.25, 1, 2, 0.3, -0.1)
    assert r.pose.yaw == pytest.approx(0.5) and r.imu_yaw == pytest.approx(0.4)
    assert convert.odometry_reading(odometry_message(Pose2D(0, 0, 0), 0, 0, 0), imu_message(None, 0, 0)).imu_yaw is None
    assert convert.stamp_parts(12.000000001) == (12, 1)


# -- profiles -------------------------------------------------------------------------------------
def test_shipped_profiles():
    h = load_profile("hexman")
    assert (h.body.length, h.body.width) == (0.526, 0.507)
    assert h.topics.color.topic == "/camera/color/image_raw" and h.topics.cmd_vel.topic == "/cmd_vel"
    assert h.topics.color.qos.reliability == "best_effort" and h.topics.cmd_vel.qos.reliability == "reliable"
    assert h.depth_encoding == "16UC1" and h.topics.ground_truth is None
    s = load_profile("sim-ros2")
    assert s.topics.ground_truth is not None and s.depth_encoding == "32FC1"


@pytest.mark.parametrize(
    "text, message",
    [
        ("colour_topic = 1", "colour_topic: unknown key"),
        ("[mount]\npitch_deg = 120", "mount.pitch_deg"),
        ('[topics.color]\ntopic = "camera raw"\ntype = "sensor_msgs/msg/Image"', "is not a ROS topic name"),
        ('[topics.cmd_vel]\ntopic = "/cmd"\ntype = "std_msgs/msg/String"', "cmd_vel.type"),
        ('[topics.odom]\ntopic = "/odom"\ntype = "nav_msgs/msg/Odometry"\nqos = { reliability = "fast" }', "topics.odom.qos.reliability"),
        ('depth_encoding = "rgb8"', "depth_encoding"),
        ("command_rate_hz = 0", "command_rate_hz"),
        ("this is = not toml", "invalid TOML"),
    ],
)
def test_bad_profiles_name_the_field(tmp_path, text, message):
    f = tmp_path / "robot.toml"
    f.write_text(text)
    with pytest.raises(ProfileError, match=message.replace(".", r"\.")) as e:
        load_profile(str(f))
    assert "\n" not in str(e.value) and str(f) in str(e.value)


def test_bad_profile_on_the_command_line_is_one_line_exit_2(tmp_path):
    f = tmp_path / "robot.toml"
    f.write_text("[limits]\nmax_linear = -1\n")
    p = subprocess.run(
        [sys.executable, "-m", "navigator.cli", "serve", "--robot", "ros2", "--robot-config", str(f)],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert p.returncode == 2
    assert p.stderr.strip().count("\n") == 0 and "limits.max_linear" in p.stderr and "Traceback" not in p.stderr
    p = subprocess.run([sys.executable, "-m", "navigator.cli", "serve", "--robot", "ros2"], cwd=ROOT, capture_output=True, text=True)
    assert p.returncode == 2 and "--robot-config" in p.stderr


def test_topic_and_qos_overrides(tmp_path):
    f = tmp_path / "robot.toml"
    f.write_text(
        '[topics.color]\ntopic = "/front/image"\ntype = "sensor_msgs/msg/CompressedImage"\nqos = { reliability = "reliable", depth = 3 }\n'
        '[topics.cmd_vel]\ntopic = "/base/cmd"\ntype = "geometry_msgs/msg/TwistStamped"\n'
    )
    p = load_profile(str(f))
    assert p.topics.color.topic == "/front/image" and p.topics.color.qos.reliability == "reliable" and p.topics.color.qos.depth == 3
    assert p.topics.odom.topic == "/odom"  # not overridden: the default
    assert p.command_stamped
    assert p.with_topics(color="/cam2/image").topics.color.topic == "/cam2/image"
    with pytest.raises(ProfileError):
        p.with_topics(color="no slash")


# -- the bridge on loopback DDS -------------------------------------------------------------------
@pytest.fixture()
def bridge(tmp_path):
    from navigator.robot.ros2.bridge import ros2_robot

    domain = own_domain()
    f = tmp_path / "robot.toml"
    f.write_text(
        'command_rate_hz = 20\n[topics.cmd_vel]\ntopic = "/unit_cmd"\ntype = "geometry_msgs/msg/Twist"\n'
        'qos = { reliability = "reliable", depth = 10 }\n'
    )
    robot, link = ros2_robot(load_profile(str(f)), domain)
    log = CommandLog(domain, "/unit_cmd")
    time.sleep(1.0)  # discovery
    yield robot, link, log
    robot.drive.close()
    _ALIVE.append((robot, link, log))  # DDS entities stay until the process ends: none is freed under a listener


_ALIVE: list = []


def test_drive_publishes_only_while_engaged_at_the_command_rate(bridge):
    robot, link, log = bridge
    t0 = time.monotonic()
    robot.drive.send(VelocityCommand(0.3, 0.0))
    time.sleep(0.5)
    assert log.since(t0) == []  # idle: nothing on the wire
    robot.link.engage(True)
    t1 = time.monotonic()
    robot.drive.send(VelocityCommand(0.3, 0.2))
    time.sleep(1.0)
    got = log.since(t1)
    assert 15 <= len(got) <= 26  # 20 Hz, steadily, with no new command sent
    assert got[-1][1] == pytest.approx(0.3) and got[-1][2] == pytest.approx(0.2)
    robot.link.engage(False)
    t2 = time.monotonic()
    time.sleep(0.6)
    after = log.since(t2)
    assert 1 <= len(after) <= 4 and all(v == 0 and w == 0 for _, v, w in after)  # a stop, then silence


def test_drive_clamps_to_the_limits_and_ramps_at_the_acceleration_limit(bridge):
    robot, link, log = bridge
    robot.link.engage(True)
    t0 = time.monotonic()
    robot.drive.send(VelocityCommand(5.0, -9.0))
    time.sleep(0.3)
    first = log.since(t0)
    assert first and first[0][1] <= 0.8 * 0.2 + 1e-6  # ramped: at most 0.8 m/s² × 0.2 s in the first command
    time.sleep(2.0)
    last = log.since(t0)[-1]
    assert last[1] == pytest.approx(1.0) and last[2] == pytest.approx(-1.5)  # clamped to max_linear, max_angular
    robot.link.engage(False)


def test_stale_frames_are_not_steered_on_and_silence_is_a_fault(bridge):
    from navigator.robot.ros2.bridge import StaleFrameError

    robot, link, log = bridge
    with pytest.raises(StaleFrameError, match="no frame yet"):
        robot.camera.capture()
    w = dds.Writer(link.dp, "/camera/color/image_raw", msgs.Image, "best_effort", 1)
    time.sleep(0.5)
    w.write(image_message(np.zeros((48, 64, 3), np.uint8), time.time() - 2.0))  # stamped 2 s ago
    assert robot.link.wait_frame(2.0)
    with pytest.raises(StaleFrameError, match="old"):
        robot.camera.capture()
    w.write(image_message(np.zeros((48, 64, 3), np.uint8), time.time()))
    time.sleep(0.3)
    frame = robot.camera.capture()
    assert frame.rgb.shape == (48, 64, 3) and frame.depth is None
    assert frame.intrinsics.width == 64  # a D435i's view at the frame's size, without CameraInfo or [intrinsics]
    assert robot.link.health() is None  # odometry never heard is waiting (discovery), not silent
    assert robot.link.awaiting() == ["odometry /odom: no publisher found"]
    time.sleep(0.7)
    assert robot.link.health() == "camera /camera/color/image_raw silent for 0.5 s"
    assert robot.link.awaiting() == ["camera /camera/color/image_raw: silent for 0.5 s", "odometry /odom: no publisher found"]
    names = {s["name"]: s for s in robot.link.sensors()}
    assert names["color"]["ok"] is False and names["color"]["status"] == "silent" and names["color"]["publishers"] == 1
    assert names["odom"]["age_s"] is None and names["odom"]["status"] == "waiting" and names["odom"]["publishers"] == 0


def test_the_supervisor_sends_zero_when_its_own_dead_man_fires():
    """The supervisor watches teleop itself: once the last teleop is older than the
    navigator's dead-man time, it sends zero on its own writer."""
    from navigator.core.messages import Mode
    from server.navproc import NavProcConfig
    from server.supervisor import Supervisor

    class Safety:
        def __init__(self):
            self.stops = []

        def stop(self, why, wait=False):
            self.stops.append(why)

    safety = Safety()
    sup = Supervisor(NavProcConfig(), safety=safety)
    sup.snap.hello = {"teleop_timeout_s": 0.3}
    state = type("S", (), {"mode": Mode.MANUAL})()
    sup.snap.state = state
    sup.deadman.teleop(time.monotonic())
    sup.check_deadman()
    assert safety.stops == []  # fresh teleop
    sup.deadman.teleop(time.monotonic() - 0.31)
    sup.check_deadman()
    assert safety.stops == ["teleop dead-man"]
    sup.check_deadman()
    assert safety.stops == ["teleop dead-man"]  # once per silence


def test_the_simulated_robot_obeys_cmd_vel_and_its_watchdog_stops_it():
    """`rownav sim robot --ros2` as a base: it drives as commanded and stops by itself when
    commands stop for its watchdog time."""
    import threading

    from navigator.robot.ros2.sim_node import SimRobotNode
    from navigator.robot.sim.field import load_field_config
    from navigator.robot.sim.render import default_intrinsics
    from navigator.robot.sim.world import SimWorld

    domain = own_domain() + 2
    world = SimWorld.create(load_field_config("tiny"), 0, intrinsics=default_intrinsics(160, 120))
    node = SimRobotNode(world, load_profile("sim-ros2"), domain, fps=5, watchdog_s=0.5)
    dp = dds.participant(domain)
    cmd = dds.Writer(dp, "/cmd_vel", msgs.Twist, "reliable", 10)
    odom = dds.LatestReader(dp, "/odom", msgs.Odometry)
    stop = threading.Event()
    th = threading.Thread(target=node.run, args=(stop,), daemon=True)
    th.start()
    try:
        time.sleep(1.0)
        assert odom.latest is not None and odom.rate() > 20
        t_end = time.monotonic() + 1.5
        while time.monotonic() < t_end:
            cmd.write(msgs.Twist(msgs.Vector3(0.4), msgs.Vector3(z=0.0)))
            time.sleep(0.05)
        assert world.robot.linear > 0.3  # obeying (accelerated at the base's own limit)
        time.sleep(0.5 + 0.6)  # watchdog, then the deceleration from 0.4 m/s at 0.8 m/s²
        assert world.robot.command == VelocityCommand.stop() and world.robot.linear < 0.05
        assert node.frames >= 5
    finally:
        stop.set()
        th.join(timeout=5)
        _ALIVE.append((node, cmd, odom))


def test_a_stamped_command_carries_the_stamp_of_the_frame_it_answers():
    """TwistStamped's stamp says which camera frame the command comes from (a robot computes the
    latency from it); a command that answers no frame (a supervisor's stop) is stamped now."""
    from navigator.robot.ros2.bridge import command_message
    from navigator.robot.ros2.profile import Ros2Profile, Topics

    topics = Topics().model_dump()
    topics["cmd_vel"]["type"] = "geometry_msgs/msg/TwistStamped"
    profile = Ros2Profile(name="t", topics=Topics(**topics))
    m = command_message(profile, VelocityCommand(0.3, 0.1), frame_stamp=1234.5)
    assert (m.header.stamp.sec, m.header.stamp.nanosec) == (1234, 500000000) and m.twist.linear.x == 0.3
    now = command_message(profile, VelocityCommand.stop())
    assert abs(now.header.stamp.sec + now.header.stamp.nanosec * 1e-9 - time.time()) < 1.0
