"""rownav against stock ROS 2 nodes (rclpy from the PyPI wheels, on rmw_fastrtps_cpp), each
scenario in a network namespace of its own that has only ``lo``:

    python -m harness.stock_ros2 robot  --ros kilted|jazzy [--encoding rgb8|bgr8|jpeg] [--depth 16UC1|32FC1]
                                        [--qos sensor|reliable] [--stamped] --out FILE.json
        a stock rclpy robot driven by ``rownav serve --robot ros2``: discovery, the sensors'
        lamps, commands at the profile's rate, /diagnostics and the planned path, the e-stop
        topic, the navigator killed, a start after its respawn, and the camera stopped
    python -m harness.stock_ros2 latency --ros kilted|jazzy [--seconds S] [--load] --out FILE.json
        camera stamp to command at a stock rclpy robot, idle or with one core kept busy
    python -m harness.stock_ros2 listen --ros kilted|jazzy [--cmd-qos reliable|sensor] --out FILE.json
        ``rownav sim robot --ros2`` serving a stock rclpy node every sensor topic, and driven by its Twist

The ROS 2 wheels live in virtual environments of their own (``scripts/setup.sh dev`` makes
``.venv-ros-kilted`` and ``.venv-ros-jazzy``): their bootstrapper re-executes every Python of
the environment it is in, so rownav never shares one with them. ``in_netns`` wraps a command.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
ROS_VENVS = {"kilted": ROOT / ".venv-ros-kilted", "jazzy": ROOT / ".venv-ros-jazzy"}
NODES = Path(__file__).resolve().parent / "rclpy_nodes.py"
FASTDDS_UDP_4MB = """<?xml version="1.0" encoding="UTF-8"?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors><transport_descriptor><transport_id>udp4mb</transport_id><type>UDPv4</type>
    <sendBufferSize>4194304</sendBufferSize><receiveBufferSize>4194304</receiveBufferSize>
  </transport_descriptor></transport_descriptors>
  <participant profile_name="udp4mb" is_default_profile="true"><rtps>
    <userTransports><transport_id>udp4mb</transport_id></userTransports><useBuiltinTransports>false</useBuiltinTransports>
  </rtps></participant>
</profiles>
"""


def ros_python(distro: str) -> Path:
    return ROS_VENVS[distro] / "bin" / "python"


def netns_prefix() -> list[str] | None:
    """How to run a command in a fresh network namespace with only ``lo`` up: as root, or in a
    user namespace; None where neither is allowed here."""
    for flags in (["-n"], ["-rn"]):
        probe = subprocess.run(["unshare", *flags, "--", "sh", "-c", "ip link set lo up"], capture_output=True, timeout=30)
        if probe.returncode == 0:
            return ["unshare", *flags, "--", "sh", "-c", 'ip link set lo up && exec "$@"', "sh"]
    return None


def render_frames(path: Path, n: int = 40) -> None:
    """Frames of the simulator's camera weaving along a row of the paper's field, for the stock
    robot to play (its camera must show a field the network knows)."""
    import numpy as np

    from navigator.robot.protocols import Pose2D
    from navigator.robot.sim.field import load_field_config
    from navigator.robot.sim.render import default_intrinsics
    from navigator.robot.sim.world import SimWorld

    world = SimWorld.create(load_field_config("paper-sugar-beet"), seed=1, intrinsics=default_intrinsics(320, 240))
    f, rgb, depth = world.field, [], []
    for i in range(n):
        x = 1.0 + 0.03 * i
        world.robot.pose = Pose2D(x, float(f.row_y(3, x)) + 0.03 * math.sin(i / n * 2 * math.pi), 0.0)
        r = world.render()
        rgb.append(r.rgb)
        depth.append(r.depth)
    np.savez_compressed(path, rgb=np.stack(rgb), depth=np.stack(depth).astype(np.float32))


def camera_topic(encoding: str) -> str:
    return "/camera/color/image_raw/compressed" if encoding == "jpeg" else "/camera/color/image_raw"


def write_profile(path: Path, encoding: str, depth: str, stamped: bool) -> None:
    cmd = "geometry_msgs/msg/TwistStamped" if stamped else "geometry_msgs/msg/Twist"
    colour = "sensor_msgs/msg/CompressedImage" if encoding == "jpeg" else "sensor_msgs/msg/Image"
    path.write_text(
        f'description = "a stock rclpy robot"\ndepth_encoding = "{depth}"\ncommand_rate_hz = 20.0\n'
        f'[topics.color]\ntopic = "{camera_topic(encoding)}"\ntype = "{colour}"\n'
        f'[topics.cmd_vel]\ntopic = "/cmd_vel"\ntype = "{cmd}"\nqos = {{ reliability = "reliable", depth = 10 }}\n'
        "[timeouts]\ncamera_s = 0.5\nodom_s = 0.5\nimu_s = 1.0\nframe_max_age_s = 0.5\ndiscovery_s = 10.0\n"
    )


def _log(path: Path) -> list[dict]:
    if not path.exists():
        return []
    out = []
    for line in path.read_text().splitlines():
        with contextlib.suppress(ValueError):
            out.append(json.loads(line))
    return out


def _commands(path: Path, since: float = 0.0) -> list[dict]:
    return [r for r in _log(path) if r.get("topic") == "/cmd_vel" and r["t"] >= since]


def _first_zero_after(path: Path, t: float, timeout: float = 5.0) -> float | None:
    """Seconds from ``t`` to the first zero command the robot heard after it."""
    end = time.time() + timeout
    while time.time() < end:
        zeros = [r["t"] for r in _commands(path, t) if r["v"] == 0.0 and r["w"] == 0.0]
        if zeros:
            return round(zeros[0] - t, 3)
        time.sleep(0.02)
    return None


def frame_latencies(cmds: list[dict]) -> dict | None:
    """Camera stamp to command at the robot, per frame: the first command carrying each frame's
    stamp (TwistStamped says which frame a command answers), median and 95th percentile, ms."""
    first: dict[float, float] = {}
    for c in cmds:
        if "stamp" in c and c["stamp"] not in first:
            first[c["stamp"]] = 1000 * (c["t"] - c["stamp"])
    ms = sorted(first.values())
    if not ms:
        return None
    return {"frames": len(ms), "p50": round(ms[len(ms) // 2], 1), "p95": round(ms[min(len(ms) - 1, int(0.95 * len(ms)))], 1)}


def robot_scenario(args, res: dict) -> dict:
    from harness.serve import Server, wait_for

    tmp = Path(tempfile.mkdtemp(prefix="stock-robot-"))
    frames, profile, log = tmp / "frames.npz", tmp / "robot.toml", tmp / "robot.jsonl"
    render_frames(frames)
    write_profile(profile, args.encoding, args.depth, args.stamped)
    res.update(ros=args.ros, encoding=args.encoding, depth=args.depth, qos=args.qos, stamped=args.stamped)
    srv = Server(tmp / "runs", field="paper-sugar-beet", extra=["--robot", "ros2", "--robot-config", str(profile)])
    node_args = ["robot", "--frames", str(frames), "--seconds", "120", "--qos", args.qos, "--encoding", args.encoding,
                 "--depth", args.depth, "--camera-topic", camera_topic(args.encoding), "--log", str(log),
                 *(["--stamped"] if args.stamped else [])]  # fmt: skip
    robot = subprocess.Popen([str(ros_python(args.ros)), str(NODES), *node_args], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        t0 = time.time()
        r = srv.client.post("/api/start", headers=srv.auth(), timeout=30)  # at once: the robot is still being discovered
        res["first_start"] = {"status": r.status_code, "answer_s": round(time.time() - t0, 2), "message": r.json().get("message")}
        res["state_after_start"] = {k: srv.state().get(k) for k in ("mode", "cause", "event", "sensors")}
        wait_for(lambda: srv.state()["mode"] == "auto", timeout=15)
        time.sleep(3.0)
        st = srv.state()
        res["sensors"] = {s["name"]: {"status": s["status"], "rate_hz": s["rate_hz"]} for s in st["sensors"]}
        cmds = _commands(log, time.time() - 2.0)
        res["command_rate_hz"] = round(len(cmds) / 2.0, 1)
        res["moving"] = any(c["v"] > 0.05 for c in cmds)
        res["frame_latency_ms"] = frame_latencies(cmds) if args.stamped else None
        diags = [r for r in _log(log) if r.get("topic") == "/diagnostics"]
        res["diagnostics"] = {"count": len(diags), "auto": any(d["mode"] == "auto" for d in diags),
                              "inputs": sorted({n for d in diags for n in d["names"]})}  # fmt: skip
        res["planned_paths"] = sum(1 for r in _log(log) if r.get("topic") == "/rownav/planned_path")
        res.update(_estop_and_kill(srv, robot, log, wait_for))
    finally:
        robot.send_signal(signal.SIGTERM)
        with contextlib.suppress(subprocess.TimeoutExpired):
            robot.wait(timeout=10)
        srv.close()
    return res


def _estop_and_kill(srv, robot, log: Path, wait_for) -> dict:
    """The e-stop topic, the navigator killed, a start after its respawn, the camera stopped."""
    res: dict = {}
    t = time.time()
    robot.send_signal(signal.SIGUSR2)  # true on /rownav/estop
    st = wait_for(lambda: (s := srv.state())["mode"] == "estop" and s, timeout=5)
    res["estop_topic"] = {"s": round(time.time() - t, 2), "cause": st["cause"], "zero_s": _first_zero_after(log, t)}
    res["estop_reset"] = srv.post("/api/estop/reset").status_code
    assert srv.post("/api/start").status_code == 200
    wait_for(lambda: srv.state()["mode"] == "auto", timeout=15)
    time.sleep(1.0)
    pid = srv.state()["navigator_pid"]
    t = time.time()
    os.kill(pid, signal.SIGKILL)
    res["killed_zero_s"] = _first_zero_after(log, t)
    t = time.time()
    r = srv.client.post("/api/start", headers=srv.auth(), timeout=60)  # a fresh navigator process discovers the robot anew
    res["respawn_start"] = {"status": r.status_code, "answer_s": round(time.time() - t, 2), "message": r.json().get("message")}
    wait_for(lambda: srv.state()["mode"] == "auto", timeout=15)
    time.sleep(1.0)
    t = time.time()
    robot.send_signal(signal.SIGUSR1)  # the camera stops
    st = wait_for(lambda: (s := srv.state())["mode"] == "fault" and s, timeout=5)
    res["camera_stopped"] = {"cause": st["cause"], "zero_s": _first_zero_after(log, t)}
    return res


def latency_scenario(args, res: dict) -> dict:
    """Camera stamp to command at a stock rclpy robot (TwistStamped: the stamp of the frame each
    command answers), over ``--seconds`` of a run, idle or with one core kept busy by another process."""
    from harness.serve import Server, wait_for

    tmp = Path(tempfile.mkdtemp(prefix="stock-latency-"))
    frames, profile, log = tmp / "frames.npz", tmp / "robot.toml", tmp / "robot.jsonl"
    render_frames(frames)
    write_profile(profile, "rgb8", "16UC1", True)
    res.update(ros=args.ros, load=args.load, seconds=args.seconds)
    busy = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if args.load else None
    srv = Server(tmp / "runs", field="paper-sugar-beet", extra=["--robot", "ros2", "--robot-config", str(profile)])
    node_args = ["robot", "--frames", str(frames), "--seconds", str(args.seconds + 60), "--stamped", "--log", str(log)]
    robot = subprocess.Popen([str(ros_python(args.ros)), str(NODES), *node_args], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        assert srv.client.post("/api/start", headers=srv.auth(), timeout=30).status_code == 200
        wait_for(lambda: srv.state()["mode"] == "auto", timeout=15)
        t0 = time.time()
        time.sleep(args.seconds)
        res["robot"] = frame_latencies(_commands(log, t0))
        run = srv.state()
        res["navigator_latency_ms"] = run.get("latency_ms")  # the navigator's own last measure, stamp to its write
        res["mode"] = run["mode"]
    finally:
        for proc in (robot, busy):
            if proc is not None:
                proc.kill()
        srv.close()
    return res


def listen_scenario(args) -> dict:
    tmp = Path(tempfile.mkdtemp(prefix="stock-listen-"))
    (tmp / "fastdds.xml").write_text(FASTDDS_UDP_4MB)
    summary, out = tmp / "sim.json", tmp / "listen.json"
    sim = subprocess.Popen(
        [sys.executable, "-m", "navigator.cli", "sim", "robot", "--ros2", "--field", "tiny", "--camera", "480x360",
         "--seconds", "16", "--summary", str(summary)],
        cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    env = dict(os.environ)
    if args.udp4mb:
        env.update(FASTRTPS_DEFAULT_PROFILES_FILE=str(tmp / "fastdds.xml"), FASTDDS_DEFAULT_PROFILES_FILE=str(tmp / "fastdds.xml"))
    listener = subprocess.run(
        [str(ros_python(args.ros)), str(NODES), "listen", "--seconds", "10", "--qos", "sensor", "--cmd-qos", args.cmd_qos,
         "--drive", "0.2,0.0", "--log", str(out)],
        env=env, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    sim.wait(timeout=60)
    res = {"ros": args.ros, "cmd_qos": args.cmd_qos, "udp4mb": args.udp4mb, "listener_rc": listener.returncode}
    res["topics"] = json.loads(out.read_text()) if out.exists() else None
    res["sim"] = json.loads(summary.read_text()) if summary.exists() else None
    return res


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="scenario", required=True)
    r = sub.add_parser("robot")
    r.add_argument("--ros", choices=sorted(ROS_VENVS), required=True)
    r.add_argument("--encoding", choices=("rgb8", "bgr8", "jpeg"), default="rgb8")
    r.add_argument("--depth", choices=("16UC1", "32FC1"), default="16UC1")
    r.add_argument("--qos", choices=("sensor", "reliable"), default="sensor")
    r.add_argument("--stamped", action="store_true")
    r.add_argument("--out", required=True)
    lat = sub.add_parser("latency")
    lat.add_argument("--ros", choices=sorted(ROS_VENVS), required=True)
    lat.add_argument("--seconds", type=float, default=30.0)
    lat.add_argument("--load", action="store_true", help="one core kept busy by another process")
    lat.add_argument("--out", required=True)
    lsn = sub.add_parser("listen")
    lsn.add_argument("--ros", choices=sorted(ROS_VENVS), required=True)
    lsn.add_argument("--cmd-qos", choices=("reliable", "sensor"), default="reliable")
    lsn.add_argument("--udp4mb", action="store_true", help="the listener's Fast DDS with 4 MB UDP buffers")
    lsn.add_argument("--out", required=True)
    args = ap.parse_args()
    res: dict = {}
    try:
        if args.scenario == "robot":
            res = robot_scenario(args, res)
        elif args.scenario == "latency":
            res = latency_scenario(args, res)
        else:
            res = listen_scenario(args)
    except Exception as exc:  # the figures so far, with what went wrong
        res["error"] = f"{type(exc).__name__}: {exc}"
    Path(args.out).write_text(json.dumps(res, indent=1))
    return 1 if "error" in res else 0


if __name__ == "__main__":
    sys.exit(main())
