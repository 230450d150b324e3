"""The simulated robot as a robot kind: a skid-steer robot at a corner of a procedural field,
in the navigator's own process, optionally with sensor faults injected."""

from __future__ import annotations

from typing import Any

from navigator.robot.kinds import InProcessSafety, KindOption, KindOptionError, RobotJob, RobotSetup, SafetyWriter


class SimKind:
    name = "sim"
    help = "the simulator, in the navigator's process"
    servable = True
    simulated_camera = True
    profile_schema = None
    options = (
        KindOption(
            "--fault",
            {
                "metavar": "SPEC",
                "default": None,
                "help": "inject sensor faults into the simulated robot: KIND@START+DURATION,... seconds after Start; kinds: no-frames, "
                "black, saturated, wrong-size, depth-nan, depth-zero, odom-frozen (e.g. black@20+2)",
            },
        ),
        KindOption(
            "--disturb",
            {
                "action": "append",
                "metavar": "SPEC",
                "default": None,
                "help": "disturb the simulated robot or its field: KIND@START+DURATION[:MAGNITUDE] seconds after Start, repeatable; "
                "kinds: push (cm), slip (share), yaw (deg), occlude (%%), weeds (m), gap (m), kink (cm)",
            },
        ),
    )

    def check(self, options: dict[str, Any]) -> None:
        spec = options.get("fault")
        if spec is not None:
            from navigator.robot.sim.faults import FaultSpecError, parse_faults

            try:
                parse_faults(spec)
            except FaultSpecError as exc:
                raise KindOptionError(str(exc)) from exc
        if options.get("disturb"):
            from navigator.robot.sim.disturb import DisturbSpecError, parse_disturbances

            try:
                parse_disturbances(options["disturb"])
            except DisturbSpecError as exc:
                raise KindOptionError(str(exc)) from exc

    def describe(self, options: dict[str, Any]) -> str:
        return "simulated robot"

    def has_field_map(self, options: dict[str, Any]) -> bool:
        return True

    def make(self, job: RobotJob, options: dict[str, Any]) -> RobotSetup:
        from navigator.robot.sim.field import load_field_config
        from navigator.robot.sim.render import default_intrinsics
        from navigator.robot.sim.world import SimWorld, row_start, sim_robot

        world = SimWorld.create(load_field_config(job.field), seed=job.seed, intrinsics=default_intrinsics(*job.camera), look=job.look)
        try:
            world.robot.pose = row_start(world.field, job.corner, job.start_row)
        except ValueError as exc:
            raise KindOptionError(str(exc)) from exc
        robot = sim_robot(world, job.corner)
        if options.get("fault"):
            from navigator.robot.sim.faults import parse_faults, with_faults

            with_faults(robot, parse_faults(options["fault"]))
        if options.get("disturb"):
            from navigator.robot.sim.disturb import parse_disturbances, with_disturbances

            with_disturbances(robot, world, parse_disturbances(options["disturb"]))
        return RobotSetup(robot, field=world.field, world=world)

    def safety(self, options: dict[str, Any]) -> SafetyWriter:
        return InProcessSafety()


KIND = SimKind()
