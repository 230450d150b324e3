"""Replay of recorded field data in shadow mode: a rosbag2 written by ``rownav sim record-bag``
(the formats a robot records), a video and a folder of images made from simulator frames,
and bags that are bad in the ways field recordings are."""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from harness.ros2 import ROOT

SUMMARY_KEYS = {"frames", "row_found_pct", "row_accepted_pct", "jitter_deg", "eor_events", "turn_votes", "fps"}
COLUMNS = ["stamp", "top_x", "bottom_x", "angle_deg", "offset_px", "eor_y", "turn", "v", "w", "fsm_state"]


def rownav(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "navigator.cli", *args], cwd=ROOT, capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def bag(tmp_path_factory) -> Path:
    """12 simulated seconds on `tiny` from S1: the row, its end and the start of a switch."""
    out = tmp_path_factory.mktemp("bags") / "tiny-s1"
    p = rownav("sim", "record-bag", "--field", "tiny", "--seed", "0", "--seconds", "12", "--out", str(out))
    assert p.returncode == 0, p.stderr
    return out


def _rows(out: Path) -> list[dict]:
    with open(out / "replay.csv") as fh:
        return list(csv.DictReader(fh))


def test_a_recorded_bag_replays_frame_by_frame(bag, tmp_path):
    from navigator.robot.ros2.bag import bag_topics

    topics = bag_topics(bag)
    assert topics["/camera/color/image_raw"] == "sensor_msgs/msg/Image" and topics["/odom"] == "nav_msgs/msg/Odometry"
    assert list(bag.glob("*.mcap"))
    out, data = tmp_path / "replay", tmp_path / "runs"
    p = rownav("replay", str(bag), "--out", str(out), "--robot-config", "sim-ros2", "--data", str(data))
    assert p.returncode == 0, p.stderr
    rows = _rows(out)
    assert len(rows) == 120 and list(rows[0]) == COLUMNS
    summary = json.loads((out / "summary.json").read_text())
    assert SUMMARY_KEYS <= set(summary) and summary["frames"] == 120
    assert summary["row_accepted_pct"] > 50 and summary["row_found_pct"] > 30 and summary["eor_events"] >= 1
    assert {r["fsm_state"] for r in rows} & {"A", "B"}  # the row's end was reached
    verify = subprocess.run(
        [str(Path(sys.executable).parent / "rerun"), "rrd", "verify", str(out / "replay.rrd")], capture_output=True, text=True
    )
    assert verify.returncode == 0, verify.stderr
    # it shows up under the dashboard's recordings
    from server.runs import RunStore

    listed = RunStore(data).list()
    assert len(listed) == 1 and listed[0]["kind"] == "replay" and listed[0]["rrd_bytes"] > 0 and listed[0]["frames"] == 120


def test_shadow_commands_match_the_in_process_navigator(bag, tmp_path):
    """The bag carries what the in-process navigator commanded on each frame; the replay's
    navigator, given the same frames and odometry, commands the same."""
    from navigator.offline.replay import replay
    from navigator.robot.replay.recordings import open_recording
    from navigator.robot.ros2.profile import load_profile

    profile = load_profile("sim-ros2")
    pairs = []
    result = replay(open_recording(bag, profile), tmp_path / "r", profile, record=False, on_step=lambda s, f: pairs.append((s, f)))
    assert result.error is None and len(pairs) == 120
    assert all(f.recorded_cmd is not None for _, f in pairs)
    worst = max(max(abs(s.cmd.v - f.recorded_cmd.linear), abs(s.cmd.w - f.recorded_cmd.angular)) for s, f in pairs)
    assert worst < 1e-9
    assert any(abs(s.cmd.w) > 1e-3 for s, _ in pairs)  # it steered: the comparison is not of zeros


def _sim_frames(n: int) -> list[np.ndarray]:
    from navigator.robot.protocols import VelocityCommand
    from navigator.robot.sim.field import load_field_config
    from navigator.robot.sim.render import default_intrinsics
    from navigator.robot.sim.world import SimDrive, SimWorld, start_pose

    world = SimWorld.create(load_field_config("tiny"), 0, intrinsics=default_intrinsics(320, 240))
    world.robot.pose = start_pose(world.field, 0, x=0.3)
    world.robot.linear = 0.3
    SimDrive(world).send(VelocityCommand(0.3, 0.0))
    frames = []
    for _ in range(n):
        frames.append(world.render().rgb)
        world.step(0.1)
    return frames


def test_a_video_of_simulator_frames_replays(tmp_path):
    video = tmp_path / "row.mp4"
    w = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"mp4v"), 10, (320, 240))
    for rgb in _sim_frames(30):
        w.write(cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    w.release()
    out = tmp_path / "replay"
    p = rownav("replay", str(video), "--out", str(out), "--data", "")
    assert p.returncode == 0, p.stderr
    rows = _rows(out)
    summary = json.loads((out / "summary.json").read_text())
    assert len(rows) == 30 == summary["frames"] and SUMMARY_KEYS <= set(summary)
    assert summary["row_accepted_pct"] > 80 and summary["row_found_pct"] > 40 and summary["jitter_deg"] is not None
    assert float(rows[-1]["stamp"]) == pytest.approx(2.9)  # the video's own clock


def test_a_folder_of_images_replays_in_name_order(tmp_path):
    folder = tmp_path / "frames"
    folder.mkdir()
    for i, rgb in enumerate(_sim_frames(12)):
        cv2.imwrite(str(folder / f"frame_{i:03d}.png"), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    out = tmp_path / "replay"
    p = rownav("replay", str(folder), "--out", str(out), "--fps", "5", "--no-record", "--data", "")
    assert p.returncode == 0, p.stderr
    rows = _rows(out)
    assert len(rows) == 12 and float(rows[1]["stamp"]) == pytest.approx(0.2)
    assert not (out / "replay.rrd").exists()


def test_a_bag_cut_short_keeps_the_frames_read(bag, tmp_path):
    cut = tmp_path / "cut"
    shutil.copytree(bag, cut)
    mcap = next(cut.glob("*.mcap"))
    os.truncate(mcap, mcap.stat().st_size // 2)
    out = tmp_path / "replay"
    p = rownav("replay", str(cut), "--out", str(out), "--robot-config", "sim-ros2", "--data", "")
    assert p.returncode == 1
    err = [line for line in p.stderr.splitlines() if line.startswith("rownav:")]
    assert len(err) == 1 and "ends early" in err[0] and "Traceback" not in p.stderr
    rows = _rows(out)
    assert 20 < len(rows) < 120 and json.loads((out / "summary.json").read_text())["frames"] == len(rows)


def test_a_missing_topic_or_an_unknown_encoding_is_one_line(bag, tmp_path):
    p = rownav("replay", str(bag), "--out", str(tmp_path / "a"), "--camera-topic", "/front/image", "--data", "")
    assert p.returncode == 2 and "no camera topic /front/image" in p.stderr and "/camera/color/image_raw" in p.stderr
    assert p.stderr.count("\n") == 1
    # a bag whose frames turn into an encoding rownav does not read after the fifth
    from navigator.robot.ros2 import msgs
    from navigator.robot.ros2.bag import BagWriter
    from navigator.robot.ros2.sim_node import image_message

    odd = tmp_path / "yuv"
    w = BagWriter(odd)
    for i, rgb in enumerate(_sim_frames(8)):
        m = image_message(rgb, 0.1 * i)
        if i >= 5:
            m = msgs.Image(
                header=m.header, height=m.height, width=m.width, encoding="yuv422", step=2 * m.width, data=bytes(2 * m.width * m.height)
            )
        w.write("/camera/color/image_raw", "sensor_msgs/msg/Image", 0.1 * i, m)
    w.close()
    out = tmp_path / "b"
    p = rownav("replay", str(odd), "--out", str(out), "--data", "")
    assert p.returncode == 1 and "yuv422" in p.stderr and "Traceback" not in p.stderr
    assert len(_rows(out)) == 5
    p = rownav("replay", str(tmp_path / "nothing-here"), "--out", str(tmp_path / "c"))
    assert p.returncode == 2 and "no such file" in p.stderr


def test_a_video_without_odometry_is_not_moved_on_the_navigators_commands(tmp_path):
    """A camera weaving along a row (±8 cm, turning with it), recorded with no odometry: the
    shadow robot stands still on its never-executed commands and the navigator knows its motion
    is unknown, so it steers on the row it sees on every frame. (Integrating the commands, as
    the replay once did, turned the expected row away: the row was taken on 75 % of these frames.)"""
    import math

    from navigator.offline.replay import replay
    from navigator.robot.protocols import Pose2D
    from navigator.robot.replay.recordings import open_recording
    from navigator.robot.sim.field import load_field_config
    from navigator.robot.sim.render import default_intrinsics
    from navigator.robot.sim.world import SimWorld

    world = SimWorld.create(
        load_field_config(str(ROOT / "scripts" / "fields" / "long-rows.toml")), seed=4, intrinsics=default_intrinsics(320, 240)
    )
    folder = tmp_path / "frames"
    folder.mkdir()
    f = world.field
    for i in range(150):
        t = i * 0.1
        x = 0.5 + 0.3 * t
        yaw = math.atan2(0.08 * 0.6 * math.cos(0.6 * t), 0.3)
        world.robot.pose = Pose2D(x, float(f.row_y(1, x)) + 0.08 * math.sin(0.6 * t), yaw)
        cv2.imwrite(str(folder / f"f{i:04d}.png"), cv2.cvtColor(world.render().rgb, cv2.COLOR_RGB2BGR))
    states = []
    res = replay(open_recording(folder, None, None, None, 10.0), tmp_path / "out", record=False, on_step=lambda s, _f: states.append(s))
    s = res.summary
    assert s["frames"] == 150 and s["row_found_pct"] >= 95 and s["row_accepted_pct"] >= 95, s
    assert abs(s["row_found_pct"] - s["row_accepted_pct"]) <= 5
    assert max(abs(st.cmd.w) for st in states) > 0.01  # the navigator did steer...
    assert all(st.pose.x == st.pose.y == st.pose.yaw == 0.0 for st in states)  # ...and nothing moved on it


def _video_turned_from_its_row(tmp_path, degrees: float, across: float) -> Path:
    """Simulator frames of a camera driven along a row, turned ``degrees`` from it and ``across``
    m beside it (a hand-held camera, a robot put down askew): a video with no odometry."""
    import math

    from navigator.robot.protocols import Pose2D
    from navigator.robot.sim.field import load_field_config
    from navigator.robot.sim.render import default_intrinsics
    from navigator.robot.sim.world import SimWorld

    world = SimWorld.create(
        load_field_config(str(ROOT / "scripts" / "fields" / "long-rows.toml")), seed=4, intrinsics=default_intrinsics(320, 240)
    )
    folder = tmp_path / "askew"
    folder.mkdir()
    for i in range(60):
        x = 0.5 + 0.03 * i
        world.robot.pose = Pose2D(x, float(world.field.row_y(1, x)) + across, math.radians(degrees))
        cv2.imwrite(str(folder / f"f{i:04d}.png"), cv2.cvtColor(world.render().rgb, cv2.COLOR_RGB2BGR))
    return folder


def test_a_video_turned_from_its_row_is_steered_on_from_its_first_frames(tmp_path):
    """Without odometry the pose stands still, so it says nothing of where the row is: the first
    row is not held to the robot's own line (the start gate: 10 degrees, 0.15 m), and a line not
    seen for a few frames is forgotten rather than kept where the robot no longer is."""
    from navigator.offline.replay import replay
    from navigator.robot.replay.recordings import open_recording

    folder = _video_turned_from_its_row(tmp_path, 14.0, 0.18)
    s = replay(open_recording(folder, None, None, None, 10.0), tmp_path / "out", record=False).summary
    assert s["row_found_pct"] >= 95 and s["row_accepted_pct"] >= s["row_found_pct"] - 5, s


def test_the_row_line_is_forgotten_only_without_odometry():
    from navigator.behaviour.row_line import RowLineEstimate
    from navigator.core.geometry import RowPose
    from navigator.robot.protocols import Pose2D

    for forget_after, stale in [(None, False), (3, True)]:
        line = RowLineEstimate(30, 10, 0.12, 12.0)
        line.remember(30, 10, forget_after=forget_after)
        line.observe(Pose2D(0.0, 0.0, 0.0), RowPose(0.0, 0.0))
        for _ in range(3):
            line.missed()
        assert line.stale is stale and (line.gate()[0] == float("inf")) is stale
        line.observe(Pose2D(0.0, 0.0, 0.0), RowPose(0.0, 0.3))  # a row 0.3 m aside: the line starts there if it was stale
        assert abs(line.line().lateral(Pose2D(0.0, 0.0, 0.0))) == pytest.approx(0.3 if stale else 0.15, abs=0.01)


def test_real_crdld_clips_without_odometry_are_steered_on_as_often_as_seen(shared_data, weights, tmp_path):
    """Videos made from real CRDLD test frames whose labels show the camera on a row (a window
    driving up the rows of one frame, swaying across them; no odometry), eight taken evenly by
    number: the navigator steers on the row on nearly every frame perception finds it (it once
    took the row on a third of them)."""
    from harness.crdld_video import base_frames, write_clip
    from navigator.offline.replay import replay
    from navigator.perception.pipeline import Detector
    from navigator.robot.replay.recordings import open_recording

    detector = Detector(threads=2)
    found = accepted = 0.0
    bases = base_frames(shared_data, "test", count=8)
    for base in bases:
        clip = write_clip(base, tmp_path / base.stem, frames=30)
        s = replay(open_recording(clip, None, None, None, 10.0), tmp_path / f"out-{base.stem}", detector=detector, record=False).summary
        assert s["frames"] == 30, s
        found += s["row_found_pct"] / len(bases)
        accepted += s["row_accepted_pct"] / len(bases)
    assert found >= 80 and accepted >= found - 10, (found, accepted)
