"""``rownav sim render`` and ``rownav sim dataset``."""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path

import cv2
import numpy as np

from navigator.cli.common import Help, UsageError, add_look_option, check_look, output_folder
from navigator.robot.protocols import Pose2D, VelocityCommand
from navigator.robot.sim.field import FieldConfig, generate_field, load_field_config
from navigator.robot.sim.render import CameraMount, FieldRenderer, default_intrinsics
from navigator.robot.sim.world import SimDrive, SimWorld, start_pose


def _fmt(v: float | None) -> str:
    return "" if v is None or not math.isfinite(v) else f"{v:.2f}"


def render_run(preset: str, seed: int, frames: int, out: Path, fps: float = 30.0, speed: float = 0.3, look: str = "stylised") -> int:
    """Drive straight along the first row at ``speed`` and write every frame with ground truth."""
    cfg = load_field_config(preset)
    world = SimWorld.create(cfg, seed, look=look)
    world.robot.pose = start_pose(world.field, row=0, x=0.0)
    world.robot.linear = speed  # already rolling: frames start at cruise speed
    SimDrive(world).send(VelocityCommand(speed, 0.0))
    out.mkdir(parents=True, exist_ok=True)
    from tqdm import tqdm

    with open(out / "gt.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["frame", "top_x", "bottom_x", "eor_y"])
        for i in tqdm(range(frames), desc="frames", file=sys.stderr, disable=frames < 2):
            r = world.render()
            top, bottom, eor = world.ground_truth_row()
            cv2.imwrite(str(out / f"rgb_{i}.png"), cv2.cvtColor(r.rgb, cv2.COLOR_RGB2BGR))
            np.save(out / f"depth_{i}.npy", r.depth)
            cv2.imwrite(str(out / f"mask_{i}.png"), r.skeleton)
            w.writerow([i, _fmt(top), _fmt(bottom), _fmt(eor)])
            world.step(1.0 / fps)
    return 0


def random_field_config(rng: np.random.Generator) -> FieldConfig:
    """A field with every variation switched on or off at random, with random strengths."""

    def var(p: float = 0.4) -> dict:
        return {"enabled": bool(rng.random() < p), "strength": float(rng.uniform(0.1, 1.0))}

    gaps = var()
    gaps.update(length=float(rng.uniform(0.3, 1.5)), per_row=float(rng.uniform(0.5, 2.0)))
    return FieldConfig(
        name="random",
        row_spacing=float(rng.uniform(0.45, 0.75)),
        seed_spacing=float(rng.uniform(0.12, 0.25)),
        rows=int(rng.integers(6, 14)),
        row_length=float(rng.uniform(6, 25)),
        growth=float(rng.uniform(0.05, 0.95)),
        headland=float(rng.uniform(2, 6)),
        verge=float(rng.uniform(0.1, 1.0)),
        weeds=var(),
        gaps=gaps,
        curvature=var(0.3),
        tramlines=var(0.3),
        illumination={"kind": str(rng.choice(["sunny", "cloudy", "shadows"])), "strength": float(rng.uniform(0, 1))},
        uneven_headland=var(0.2),
        irregular_spacing=var(0.3),
    )


def random_pose(f, rng: np.random.Generator) -> Pose2D:
    """A robot pose in or before a row: edge rows and row ends are over-represented."""
    c = f.config
    r = rng.random()
    row = int(rng.choice([0, f.rows - 1])) if r < 0.3 else int(rng.integers(0, f.rows))
    forward = rng.random() < 0.5
    if rng.random() < 0.35:  # near the end of the row ahead: end-of-row views
        dist_to_end = rng.uniform(0.5, 4.0)
        x = c.row_length - dist_to_end if forward else dist_to_end
    else:
        x = rng.uniform(-0.8, c.row_length)
    yaw = (0.0 if forward else math.pi) + math.radians(float(np.clip(rng.normal(0, 5), -15, 15)))
    lateral = float(np.clip(rng.normal(0, 0.05), -0.15, 0.15))
    return Pose2D(float(x), float(f.row_y(row, float(np.clip(x, 0, c.row_length)))) + lateral, yaw)


def make_dataset(n: int, out: Path, seed: int = 0, size: int = 512, per_field: int = 20) -> int:
    """N randomised frames in the CRDLD layout: image/i.jpg (size x size), depth/i.png (8-bit,
    near = bright), label/i.png (256 x 256 skeletons)."""
    rng = np.random.default_rng(seed)
    for sub in ("image", "depth", "label"):
        (out / sub).mkdir(parents=True, exist_ok=True)
    k = default_intrinsics(size, size)
    from tqdm import tqdm

    renderer = None
    for i in tqdm(range(n), desc="frames", file=sys.stderr):
        if renderer is None or i % per_field == 0:
            cfg = random_field_config(rng)
            f = generate_field(cfg, int(rng.integers(0, 2**31)))
            mount = CameraMount(height=float(rng.uniform(0.55, 0.95)), pitch_deg=float(rng.uniform(12, 26)))
            renderer = FieldRenderer(f, k, mount)
        pose = random_pose(renderer.field, rng)
        r = renderer.render(pose, i)
        cv2.imwrite(str(out / "image" / f"{i}.jpg"), cv2.cvtColor(r.rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 92])
        z = np.nan_to_num(r.depth, nan=0.0)
        rel = np.where(z > 0, 255 * (1 - np.clip(z / 10.0, 0, 1)), 0).astype(np.uint8)
        cv2.imwrite(str(out / "depth" / f"{i}.png"), rel)
        lab = cv2.resize(r.skeleton, (256, 256), interpolation=cv2.INTER_AREA)
        cv2.imwrite(str(out / "label" / f"{i}.png"), np.where(lab >= 64, 255, 0).astype(np.uint8))
    return 0


def cmd_sim_render(args: argparse.Namespace) -> int:
    from navigator.robot.sim.field import FieldConfigError

    if args.frames < 1:
        raise UsageError("--frames must be at least 1")
    if args.fps <= 0:
        raise UsageError("--fps must be positive")
    if not 0 < args.speed <= 1.0:
        raise UsageError("--speed must be in (0, 1] m/s (the robot's top speed is 1 m/s)")
    check_look(args.look)
    out = output_folder(args.out, "--out")
    try:
        return render_run(args.field, args.seed, args.frames, out, fps=args.fps, speed=args.speed, look=args.look)
    except FieldConfigError as exc:
        raise UsageError(str(exc)) from exc


def cmd_sim_dataset(args: argparse.Namespace) -> int:

    if args.n < 1:
        raise UsageError("--n must be at least 1")
    if not 64 <= args.size <= 2048:
        raise UsageError("--size must be between 64 and 2048 pixels")
    out = output_folder(args.out, "--out")
    for sub in ("image", "depth", "label"):
        if (out / sub).exists() and not (out / sub).is_dir():
            raise UsageError(f"--out {out}: {out / sub} exists and is not a folder")
    return make_dataset(args.n, out, seed=args.seed, size=args.size)


def cmd_sim_textures(args: argparse.Namespace) -> int:
    from navigator.robot.sim.textures import TextureBankError, main_textures

    data = Path(args.data)
    if not (data / "image").is_dir() or not (data / "label").is_dir():
        raise UsageError(f"--data {data}: expected a folder with image/ and label/ (the CRDLD layout)")
    out = Path(args.out)
    if out.is_dir():
        raise UsageError(f"--out {out} is a folder; give a file name (e.g. bank.npz)")
    if out.suffix != ".npz":
        raise UsageError(f"--out {out}: the bank is a .npz file")
    if args.frames is not None and args.frames < 1:
        raise UsageError("--frames must be at least 1")
    try:
        return main_textures(str(data), str(out), frames=args.frames)
    except TextureBankError as exc:
        raise UsageError(str(exc)) from exc


def add_parser(sub) -> None:
    sim = sub.add_parser(formatter_class=Help, name="sim", help="the simulated field and robot")
    simsub = sim.add_subparsers(
        dest="sim_command", metavar="render|dataset|textures|robot|record-bag", parser_class=argparse.ArgumentParser
    )
    r = simsub.add_parser(
        formatter_class=Help, name="render", help="drive along the first row and write RGB, depth, masks and ground truth"
    )
    r.add_argument("--field", default="paper-sugar-beet", help="preset name or TOML file")
    r.add_argument("--seed", type=int, default=0, help="field seed")
    r.add_argument("--frames", type=int, default=30, help="frames to write")
    r.add_argument("--out", required=True, metavar="DIR", help="folder for rgb_i.png, depth_i.npy, mask_i.png and gt.csv")
    r.add_argument("--fps", type=float, default=30.0, help="camera frame rate (default 30)")
    r.add_argument("--speed", type=float, default=0.3, help="forward speed, m/s (default 0.3)")
    add_look_option(r)
    r.set_defaults(func=cmd_sim_render)
    ds = simsub.add_parser(formatter_class=Help, name="dataset", help="a randomised training set in the CRDLD layout")
    ds.add_argument("--n", type=int, required=True, help="number of frames")
    ds.add_argument("--out", required=True, metavar="DIR", help="folder for image/, depth/ and label/")
    ds.add_argument("--seed", type=int, default=0, help="seed of the random fields and poses")
    ds.add_argument("--size", type=int, default=512, help="image size in pixels a side")
    ds.set_defaults(func=cmd_sim_dataset)
    tx = simsub.add_parser(
        formatter_class=Help, name="textures", help="cut the photo-textured look's bank (plants, soil, grass) from labelled frames"
    )
    tx.add_argument(
        "--data", required=True, metavar="DIR", help="labelled frames in the CRDLD layout (image/, label/), e.g. the train split"
    )
    tx.add_argument("--out", required=True, metavar="FILE", help="the bank, a .npz file")
    tx.add_argument("--frames", type=int, default=None, help="look at no more than this many frames")
    tx.set_defaults(func=cmd_sim_textures)
    from navigator.cli.robot import add_parsers as add_robot_parsers

    add_robot_parsers(simsub)
