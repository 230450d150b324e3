"""rownav against stock ROS 2 nodes: rclpy from the PyPI wheels, Kilted (Fast DDS 3.2) and Jazzy
(Fast DDS 2.14) on rmw_fastrtps_cpp, in both directions, every process of a scenario in a
network namespace that has only ``lo`` (``harness/stock_ros2.py``).

The wheels live in virtual environments of their own that ``scripts/setup.sh dev`` makes
(``.venv-ros-kilted``, ``.venv-ros-jazzy``); where they could not be installed the tests skip,
saying so."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from harness.stock_ros2 import ROOT, netns_prefix, ros_python

pytest.importorskip("cyclonedds", reason="the ROS 2 bridge needs cyclonedds (scripts/setup.sh)")
NETNS = netns_prefix()
if NETNS is None:
    pytest.skip("needs a network namespace of its own (unshare -n as root, or user namespaces)", allow_module_level=True)


def _needs(distro: str) -> None:
    if not ros_python(distro).exists():
        pytest.skip(f"the ROS 2 {distro} wheels are not installed in .venv-ros-{distro} (scripts/setup.sh dev makes it)")


def _scenario(tmp_path: Path, *argv: str) -> dict:
    out = tmp_path / "result.json"
    cmd = [*NETNS, sys.executable, "-m", "harness.stock_ros2", *argv, "--out", str(out)]
    p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=400)
    assert out.exists(), p.stdout[-2000:] + p.stderr[-3000:]
    res = json.loads(out.read_text())
    assert "error" not in res, (res, p.stderr[-3000:])
    return res


ROBOTS = [
    ("kilted", "rgb8", "16UC1", "sensor", False),
    ("kilted", "bgr8", "32FC1", "reliable", True),
    ("kilted", "jpeg", "16UC1", "sensor", False),
    ("jazzy", "rgb8", "32FC1", "sensor", False),
    ("jazzy", "bgr8", "16UC1", "reliable", True),
]


@pytest.mark.parametrize(("distro", "encoding", "depth", "qos", "stamped"), ROBOTS)
def test_serve_drives_a_stock_rclpy_robot(tmp_path, distro, encoding, depth, qos, stamped):
    """``rownav serve --robot ros2`` and a stock rclpy robot: a start made before the robot is
    discovered waits for it; every sensor arrives at its rate (best-effort and reliable writers);
    commands flow at the profile's rate (Twist or TwistStamped); /diagnostics and the planned path
    reach the robot; true on /rownav/estop latches the e-stop; the navigator killed is a zero
    command within 0.5 s, and the start after its respawn waits for discovery, not faults; the
    camera stopped is a fault naming the topic and a zero command within its timeout + 0.5 s."""
    _needs(distro)
    argv = ["robot", "--ros", distro, "--encoding", encoding, "--depth", depth, "--qos", qos, *(["--stamped"] if stamped else [])]
    r = _scenario(tmp_path, *argv)
    assert r["first_start"]["status"] == 200, r["first_start"]
    assert all(s["status"] == "ok" and s["rate_hz"] >= 8 for s in r["sensors"].values()), r["sensors"]
    assert set(r["sensors"]) == {"color", "depth", "camera_info", "odom", "imu"}
    assert 15 <= r["command_rate_hz"] <= 25 and r["moving"], r
    assert r["diagnostics"]["count"] >= 2 and r["diagnostics"]["auto"] and "rownav: input color" in r["diagnostics"]["inputs"]
    assert r["planned_paths"] >= 1
    assert r["estop_topic"]["cause"] == "emergency stop by ROS topic /rownav/estop" and r["estop_topic"]["zero_s"] is not None
    assert r["estop_reset"] == 200
    assert r["killed_zero_s"] is not None and r["killed_zero_s"] <= 0.5
    assert r["respawn_start"]["status"] == 200, r["respawn_start"]
    topic = "/camera/color/image_raw/compressed" if encoding == "jpeg" else "/camera/color/image_raw"
    assert r["camera_stopped"]["cause"] == f"camera {topic} silent for 0.5 s"
    assert r["camera_stopped"]["zero_s"] is not None and r["camera_stopped"]["zero_s"] <= 0.5 + 0.5 + 0.1  # the timeout, + 0.5, + a frame


@pytest.mark.parametrize(("distro", "cmd_qos"), [("kilted", "reliable"), ("kilted", "sensor"), ("jazzy", "reliable"), ("jazzy", "sensor")])
def test_the_simulator_serves_a_stock_rclpy_node_and_obeys_it(tmp_path, distro, cmd_qos):
    """``rownav sim robot --ros2`` and a stock rclpy node: every sensor topic at its rate (the
    node's Fast DDS with 4 MB UDP buffers, as docs/ROBOTS.md says a subscriber of images needs),
    and the node's Twist drives the robot, from a reliable or a best-effort publisher."""
    _needs(distro)
    r = _scenario(tmp_path, "listen", "--ros", distro, "--cmd-qos", cmd_qos, "--udp4mb")
    assert r["listener_rc"] == 0, r
    assert all(t["rate_hz"] >= 8 for t in r["topics"].values()), r["topics"]
    assert r["sim"]["distance_m"] > 0.5, r["sim"]  # it drove on the node's commands
