"""Robot kinds are plug-ins: a kind registered from this file (a toy robot) is served with the
dashboard, its options parsed and checked, its safety writer used by the supervisor, without
any server module knowing of it; and no module outside a kind compares a kind's name."""

from __future__ import annotations

import ast
import time
from pathlib import Path
from typing import Any

import pytest

from navigator.robot.kinds import (
    BUILTIN,
    KindOption,
    KindOptionError,
    RobotJob,
    RobotKind,
    RobotSetup,
    kind_names,
    register,
    robot_kind,
)
from navigator.robot.link import NullLink

ROOT = Path(__file__).resolve().parent.parent


class ToySafety:
    def __init__(self) -> None:
        self.stops: list[tuple[float, str]] = []

    def stop(self, why: str, wait: bool = False) -> None:
        self.stops.append((time.time(), why))


class ToyLink(NullLink):
    """The toy's world moves with the steps; it tells nobody its true pose."""

    simulated = True

    def __init__(self, world) -> None:
        self.world = world

    def advance(self, dt: float) -> None:
        self.world.step(dt)


class ToyKind:
    """A toy robot: the simulator's physics and camera behind a kind of its own, slower."""

    name = "toy"
    help = "a toy robot for the plug-in test"
    servable = True
    simulated_camera = False
    profile_schema = None
    options = (KindOption("--toy-speed", {"type": float, "default": 0.5, "help": "the toy's top speed, m/s"}),)

    def check(self, options: dict[str, Any]) -> None:
        if not 0 < options.get("toy_speed", 0.5) <= 1.0:
            raise KindOptionError("--toy-speed must be in (0, 1] m/s")

    def describe(self, options: dict[str, Any]) -> str:
        return f"toy robot at {options.get('toy_speed', 0.5)} m/s"

    def has_field_map(self, options: dict[str, Any]) -> bool:
        return False

    def make(self, job: RobotJob, options: dict[str, Any]) -> RobotSetup:
        from navigator.robot.sim.field import load_field_config
        from navigator.robot.sim.render import default_intrinsics
        from navigator.robot.sim.world import SimWorld, corner_start, sim_robot

        world = SimWorld.create(load_field_config(job.field), seed=job.seed, intrinsics=default_intrinsics(*job.camera))
        world.robot.pose = corner_start(world.field, job.corner)
        robot = sim_robot(world)
        robot.name, robot.link = "toy", ToyLink(world)
        robot.max_linear = options.get("toy_speed", 0.5)
        return RobotSetup(robot)

    def safety(self, options: dict[str, Any]) -> ToySafety:
        return ToySafety()


KIND = register(ToyKind())


def test_the_built_in_kinds_and_a_registered_one():
    assert isinstance(KIND, RobotKind)
    assert {"sim", "ros2", "replay", "toy"} <= set(kind_names())
    assert set(kind_names(servable=True)) >= {"sim", "ros2", "toy"} and "replay" not in kind_names(servable=True)
    assert robot_kind("toy") is KIND
    with pytest.raises(KeyError, match="unknown robot kind 'boat'"):
        robot_kind("boat")


def test_serve_takes_a_registered_kind_and_its_options(tmp_path):
    from navigator.cli import build_parser
    from navigator.cli.common import UsageError
    from navigator.cli.serve import robot_options

    parser = build_parser()
    args = parser.parse_args(["serve", "--robot", "toy", "--toy-speed", "0.3"])
    kind, options = robot_options(args)
    assert kind is KIND and options == {"toy_speed": 0.3}
    with pytest.raises(UsageError, match="--fault is for --robot sim"):
        robot_options(parser.parse_args(["serve", "--robot", "toy", "--fault", "black@1+1"]))
    with pytest.raises(UsageError, match="--toy-speed must be"):
        robot_options(parser.parse_args(["serve", "--robot", "toy", "--toy-speed", "3"]))
    with pytest.raises(UsageError, match="--toy-speed is for --robot toy"):
        robot_options(parser.parse_args(["serve", "--toy-speed", "0.2"]))
    with pytest.raises(UsageError, match="--robot-config is for --robot ros2"):
        robot_options(parser.parse_args(["serve", "--robot-config", "hexman"]))


def test_the_dashboard_serves_a_registered_kind(tmp_path):
    """The toy kind, registered here, served by the unchanged supervisor: its navigator process
    imports this module to find it, the state names it, Start drives it, the field map is absent
    (it has none), and the e-stop reaches the toy's own safety writer."""
    from fastapi.testclient import TestClient

    from navigator.robot.kinds import kind_module
    from server.app import create_app
    from server.deps import ServeSettings
    from server.navproc import NavProcConfig

    nav = NavProcConfig(field="tiny", data=str(tmp_path / "runs"), record=False, robot="toy", robot_module=kind_module(KIND),
                        robot_options={"toy_speed": 0.3})  # fmt: skip
    app = create_app(ServeSettings(token="t", navigator=nav, viser_port=None, rerun_web_port=None))
    auth = {"Authorization": "Bearer t", "X-Operator": "tester"}
    with TestClient(app) as client:
        state = _wait(lambda: (s := client.get("/api/state").json())["seq"] > 0 and s)  # the navigator's own state
        assert state["robot"] == "toy"
        assert state["mode"] == "idle" and state["pose_true"] is None
        cfg = client.get("/api/config").json()
        assert cfg["robot_kind"] == "toy" and cfg["look"] is None
        assert client.get("/api/field").status_code == 404  # no field map: the toy says it has none
        assert client.post("/api/start", headers=auth).json()["accepted"]
        moved = _wait(lambda: (s := client.get("/api/state").json())["mode"] == "auto" and s["pose"]["x"] > 0.2 and s, 60)
        assert 0 < moved["cmd"]["v"] <= 0.3 + 1e-9  # the toy's own speed limit
        assert client.post("/api/estop", headers=auth).json()["accepted"]
        assert any("emergency stop by tester" in why for _, why in app.state.supervisor.safety.stops)


def _wait(fn, timeout: float = 60.0):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        got = fn()
        if got:
            return got
        time.sleep(0.1)
    raise AssertionError(f"not within {timeout} s")


KIND_MODULES = {ROOT / "navigator/robot/kinds.py", *(ROOT / (m.replace(".", "/") + ".py") for m in BUILTIN.values())}


def test_no_module_outside_a_kind_compares_a_kind_name():
    """A kind is a plug-in: no ``robot == "ros2"`` anywhere but in the kinds themselves."""
    names = set(BUILTIN)
    found = []
    for path in [*ROOT.glob("navigator/**/*.py"), *ROOT.glob("server/**/*.py")]:
        if path in KIND_MODULES:
            continue
        text = path.read_text()
        for node in ast.walk(ast.parse(text)):
            if not isinstance(node, ast.Compare):
                continue
            sides = [node.left, *node.comparators]
            consts = {s.value for s in sides if isinstance(s, ast.Constant) and isinstance(s.value, str)}
            others = " ".join(ast.get_source_segment(text, s) or "" for s in sides if not isinstance(s, ast.Constant))
            if consts & names and ("robot" in others or "kind" in others):
                found.append(f"{path.relative_to(ROOT)}:{node.lineno}: {ast.get_source_segment(text, node)}")
    assert not found, found
