"""Sensor faults injected into the simulated robot: the navigator does not steer on them, slows,
pauses once a fault has lasted 0.5 s with the sensor named, and resumes only when the operator
says so, never by itself. On the simulated clock, so exact and fast; and once through serve."""

from __future__ import annotations

import re

import numpy as np
import pytest

from harness.serve import Server, wait_for
from navigator.core.messages import Mode, Resume, Start, Stop
from navigator.robot.sim.faults import Fault, FaultSpecError, parse_faults, with_faults
from navigator.runtime.sensor_guard import depth_problem, frame_problem
from navigator.runtime.session import sim_session


def test_fault_specs():
    assert parse_faults("black@20+2, no-frames@5+0.5") == [Fault("black", 20.0, 2.0), Fault("no-frames", 5.0, 0.5)]
    assert parse_faults("odom-frozen") == [Fault("odom-frozen", 10.0, 2.0)]
    for bad, words in (
        ("purple@1+1", "unknown kind"),
        ("black@x+1", "KIND@START+DURATION"),
        ("black@1+0", "DURATION > 0"),
        ("", "no fault"),
    ):
        with pytest.raises(FaultSpecError, match=re.escape(words)):
            parse_faults(bad)


def test_the_checks_pass_a_field_and_catch_garbage():
    s = sim_session("tiny", camera=(160, 120))
    f = s.navigator.robot.camera.capture()
    assert frame_problem(f) is None and depth_problem(f) is None
    from dataclasses import replace

    assert frame_problem(replace(f, rgb=np.zeros_like(f.rgb))) == "camera: black frames"
    assert frame_problem(replace(f, rgb=np.full_like(f.rgb, 255))) == "camera: saturated frames"
    assert "wrong size" in frame_problem(replace(f, rgb=f.rgb[::2, ::2]))
    assert depth_problem(replace(f, depth=np.full_like(f.depth, np.nan))) == "depth: no returns (all NaN or zero)"
    assert depth_problem(replace(f, depth=np.zeros_like(f.depth))) is not None


def _run(kind: str, start: float = 4.0, duration: float = 1.5):
    s = sim_session("tiny", camera=(160, 120), always_capture=True)
    nav, robot = s.navigator, s.navigator.robot
    with_faults(robot, [Fault(kind, start, duration)])
    nav.submit(Start(source="test"))
    states = []
    while robot.clock.now() < start + duration + 2.0:
        states.append(nav.step())
        robot.link.advance(s.config.period)
    return s, states


@pytest.mark.parametrize(
    "kind, named",
    [
        ("no-frames", "camera: no frames"),
        ("black", "camera: black frames"),
        ("saturated", "camera: saturated frames"),
        ("wrong-size", "camera: frames of the wrong size"),
        ("depth-nan", "depth: no returns"),
        ("depth-zero", "depth: no returns"),
        ("odom-frozen", "odometry: frozen"),
    ],
)
def test_a_fault_slows_then_pauses_with_the_sensor_named_and_waits_for_the_operator(kind, named):
    s, states = _run(kind)
    before = [st for st in states if st.t < 4.0 and st.mode is Mode.AUTO]
    assert before and max(st.cmd.v for st in before) > 0.2  # driving before the fault
    faulty = [st for st in states if st.sensor_fault]
    assert faulty and faulty[0].sensor_fault.startswith(named)
    first = faulty[0]
    assert first.mode is Mode.AUTO and first.cmd.v <= 0.5 * max(st.cmd.v for st in before) + 1e-9  # slowed at once
    paused = next(st for st in states if st.mode is Mode.PAUSED)
    assert paused.t - first.t == pytest.approx(0.5, abs=0.11)  # after 0.5 s of it
    assert named in paused.cause and paused.cmd.v == 0 and paused.cmd.w == 0
    assert "paused: " + named in " ".join(e.text for _, e in s.navigator.events)
    after = [st for st in states if st.t >= 4.0 + 1.5 + 0.2]
    assert after and all(st.mode is Mode.PAUSED and st.cmd.v == 0 for st in after)  # never resumes by itself
    if kind != "odom-frozen":  # a frozen odometry shows only while driving
        assert after[-1].sensor_fault is None  # the data is back
    nav = s.navigator
    assert nav.submit(Resume(source="operator")).accepted
    robot = nav.robot
    moving = []
    for _ in range(15):
        moving.append(nav.step())
        robot.link.advance(s.config.period)
    assert moving[-1].mode is Mode.AUTO and moving[-1].cmd.v > 0.1 and moving[-1].cause is None


def test_garbage_frames_are_not_steered_on():
    _, states = _run("black", start=4.0, duration=0.4)  # shorter than the pause
    during = [st for st in states if st.sensor_fault == "camera: black frames"]
    assert during and all(not st.perception.row_found or st.perception.row_source != "tsm" for st in during)
    assert all(st.mode is Mode.AUTO for st in states)  # 0.4 s: slowed, not paused


def test_a_stop_is_never_undone_by_the_data_coming_back():
    s = sim_session("tiny", camera=(160, 120), always_capture=True)
    nav, robot = s.navigator, s.navigator.robot
    with_faults(robot, [Fault("black", 2.0, 1.0)])
    nav.submit(Start(source="t"))
    for _ in range(25):
        nav.step()
        robot.link.advance(0.1)
    assert nav.submit(Stop(source="operator")).accepted
    for _ in range(30):
        st = nav.step()
        robot.link.advance(0.1)
    assert st.mode is Mode.IDLE and st.cmd.v == 0


def test_serve_with_a_fault_names_the_sensor_on_its_lamp(tmp_path):
    srv = Server(tmp_path / "runs", extra=["--fault", "black@2+3"])
    try:
        assert srv.post("/api/start").json()["accepted"]
        st = wait_for(lambda: (s := srv.state())["mode"] == "paused" and s, timeout=30)
        assert "camera: black frames" in st["cause"] and st["lamps"]["camera"] is False
        assert st["sensor_fault"] == "camera: black frames"
        wait_for(lambda: srv.state()["sensor_fault"] is None, timeout=10)
        assert srv.state()["mode"] == "paused"
        assert srv.post("/api/resume").json()["accepted"]
        wait_for(lambda: srv.state()["mode"] == "auto" and srv.state()["cmd"]["v"] > 0.05, timeout=10)
    finally:
        srv.close()
    import subprocess
    import sys

    from harness.serve import ROOT

    p = subprocess.run([sys.executable, "-m", "navigator.cli", "serve", "--fault", "purple@1"], cwd=ROOT, capture_output=True, text=True)
    assert p.returncode == 2 and "unknown kind 'purple'" in p.stderr and p.stderr.count("\n") == 1
