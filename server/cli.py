"""``rownav serve`` once its options are checked (``navigator.cli.serve``): the supervisor with
the dashboard and the simulated robot, on uvicorn."""

from __future__ import annotations

import argparse
from pathlib import Path

import uvicorn

from server.app import create_app
from server.deps import ServeSettings


def serve(args: argparse.Namespace, data: Path, token: str, generated: bool) -> int:
    settings = ServeSettings(
        token=token,
        data=data,
        field=args.field,
        seed=args.seed,
        direction=args.direction,
        rows=args.rows,
        host=args.host,
        port=args.port,
        viser_port=None if args.no_viser else args.viser_port,
        rerun_web_port=None if args.no_rerun else args.rerun_port,
        rerun_grpc_port=None if args.no_rerun else args.rerun_grpc_port,
        robot=args.robot,
        robot_config=args.robot_config,
        domain_id=args.domain_id,
        dds_interface=args.dds_interface,
    )
    app = create_app(settings)
    url = f"http://{args.host}:{args.port}/"
    robot = "simulated robot" if args.robot == "sim" else f"ROS 2 robot {args.robot_config}, DDS domain {args.domain_id}"
    print(f"rownav: dashboard at {url}  ({robot}, field {args.field}, seed {args.seed})", flush=True)
    if generated:
        print(f"rownav: control token (printed once; set --token or ROWNAV_TOKEN to choose one): {token}", flush=True)
    uvicorn.run(app, host=args.host, port=args.port, log_level="warning")
    return 0
