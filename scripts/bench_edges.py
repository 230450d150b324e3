#!/usr/bin/env python
"""Field edges called by O_F on real frames: CRDLD train and test, the four real edge frames, and
the tyre-track and late-canopy groups of ``scripts/crdld_train_tracks.toml``.

    python scripts/bench_edges.py [--json docs/bench/edges.json] [--limit N]
    python scripts/bench_edges.py --loop tramlines:1:S2 paper-sugar-beet:11:S2 [--json ...]

Every CRDLD frame is from inside a field (rows on both sides of the base image; the dataset's
crops and rotations only cut them off), so an edge called on one is a false edge; the four
``field-edge-examples`` frames are real edges. Each frame is decided on the network's mask (with
its RGB, as the navigator does) and on its label, with the shipped O_F and with the view rule off
(``OrientationConfig.min_view=None``). The view rule's threshold was chosen on train frames 0-599
alone: the rows "train_600_749" and the test split are frames that played no part in it.
``--loop``: simulated corners in lockstep, counting the frames on which the view rule turned an
edge into ``none`` (none: the run is the same as without it).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

import cv2

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from navigator.core.paths import shared_dataset  # noqa: E402
from navigator.evaluate.report import emit_report, new_report  # noqa: E402
from navigator.perception.frame_groups import load_frame_groups  # noqa: E402
from navigator.perception.imageio import list_images, read_image  # noqa: E402
from navigator.perception.orientation import OrientationConfig, turning_direction  # noqa: E402
from navigator.perception.pipeline import Detector  # noqa: E402
from navigator.perception.triangle_scan import triangle_scan  # noqa: E402

GROUPS = Path(__file__).resolve().parent / "crdld_train_tracks.toml"
RULES = {"shipped": OrientationConfig(), "view_rule_off": replace(OrientationConfig(), min_view=None)}


def decide(det: Detector, image: Path, label: Path | None) -> dict:
    """The turn on the network's mask and on the label, under each rule."""
    rgb = read_image(image)
    if rgb.shape[:2] != (512, 512):
        rgb = cv2.resize(rgb, (512, 512))
    d = det(rgb)
    out = {f"net_{k}": turning_direction(d.mask, d.mask_line, cfg, rgb).turn for k, cfg in RULES.items()}
    if label is not None and label.exists():
        lab = cv2.imread(str(label), cv2.IMREAD_GRAYSCALE)
        line = triangle_scan(lab)
        out |= {f"label_{k}": turning_direction(lab, line, cfg).turn for k, cfg in RULES.items()}
    return out


def tally(rows: dict[str, dict], names: set[str] | None = None) -> dict:
    """Frames and edges called per decision, over ``names`` (all when None)."""
    sel = [r for n, r in rows.items() if names is None or n in names]
    keys = sorted({k for r in sel for k in r})
    res = {"frames": len(sel)}
    for k in keys:
        called = sorted((n for n, r in rows.items() if (names is None or n in names) and r.get(k, "none") != "none"), key=_num)
        res[f"edges_{k}"] = len(called)
        if len(called) <= 30:
            res[f"frames_{k}"] = called
    return res


def loop_suppressions(specs: list[str]) -> list[dict]:
    """Each FIELD:SEED:CORNER run to its end with the view rule's refusals counted."""
    import navigator.perception.orientation as orientation
    from harness.fields import BENCH_FIELDS
    from navigator.core.messages import Mode, Start
    from navigator.runtime.session import sim_session

    refused: list[str] = []
    rule = orientation.edge_in_view

    def counting(line, sweeps, turn, shape, cfg):
        ok = rule(line, sweeps, turn, shape, cfg)
        if not ok:
            refused.append(turn)
        return ok

    orientation.edge_in_view = counting
    out = []
    for spec in specs:
        field, seed, corner = spec.split(":")
        refused.clear()
        s = sim_session(BENCH_FIELDS.get(field, field), int(seed), corner)
        s.navigator.submit(Start(source="bench_edges"))
        cfg = s.world.field.config
        limit = cfg.rows * (cfg.row_length / 0.3 * 2.0 + 60.0) + 60.0
        st = s.navigator.run_lockstep(limit, lambda st: st.mode in (Mode.DONE, Mode.FAULT, Mode.PAUSED))
        out.append({"run": spec, "mode": st.mode.value, "rows_done": st.rows_done, "edges_refused": len(refused)})
        print(out[-1], flush=True)
    orientation.edge_in_view = rule
    return out


def _num(name: str) -> int:
    stem = Path(name).stem
    return int(stem) if stem.isdigit() else 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", default=None)
    ap.add_argument("--limit", type=int, default=None, help="at most this many frames per split (a quick look)")
    ap.add_argument("--weights", default=None, help="another ONNX network (default: the shipped one)")
    ap.add_argument("--loop", nargs="+", default=None, metavar="FIELD:SEED:CORNER", help="count the rule's refusals in these runs")
    a = ap.parse_args()
    if a.loop:
        cv2.setNumThreads(1)
        report = json.loads(Path(a.json).read_text()) if a.json and Path(a.json).exists() else new_report(benchmark="edges")
        report["loop"] = {"date": time.strftime("%Y-%m-%d"), "runs": loop_suppressions(a.loop)}
        emit_report(report, a.json)
        return 0
    root = shared_dataset()
    if root is None:
        print("the shared dataset (../shared/data/crdld-rgbd) is not here", file=sys.stderr)
        return 2
    edges = root.parent / "field-edge-examples"
    det = Detector(weights=a.weights)
    t0 = time.perf_counter()
    per = {}
    for split in ("train", "test"):
        per[split] = {p.name: decide(det, p, root / split / "label" / p.name) for p in list_images(root / split / "image")[: a.limit]}
    per["edge"] = {p.name: decide(det, p, None) for p in list_images(edges / "image")} if (edges / "image").exists() else {}
    train = per["train"]
    report = new_report(benchmark="edges", weights=a.weights or "shipped")
    report["summary"] = {
        "train_0_599 (tuning)": tally(train, {n for n in train if _num(n) < 600}),
        "train_600_749 (held out)": tally(train, {n for n in train if _num(n) >= 600}),
        "test": tally(per["test"]),
        "real_edges (all should be edges)": tally(per["edge"]),
    }
    for name, frames in load_frame_groups(GROUPS).items():
        report["summary"][f"group {name}"] = tally(train, frames)
    report["wall_s"] = round(time.perf_counter() - t0, 1)
    for k, v in report["summary"].items():
        print(k, {x: y for x, y in v.items() if x.startswith(("frames", "edges"))})
    emit_report(report, a.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
