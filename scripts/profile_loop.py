#!/usr/bin/env python
"""Where a closed-loop step's time goes: the network, the scans on its mask, rendering, the
field behaviour, and the rest, per camera frame, on one simulated corner in lockstep (the
navigator's network on one thread, as in every benchmark).

    python scripts/profile_loop.py [--field paper-sugar-beet] [--seed 1] [--corner S1]
                                   [--seconds 120] [--weights PATH] [--hash FILE] [--json OUT]

Each part is timed with perf_counter around the call that does it (no profiler's overhead);
"rest" is the step's wall time less the parts. With ``--hash``, the rendered frames' SHA-256s are
written too, so that a change to the renderer can be checked to leave every pixel as it was.
"""

from __future__ import annotations

import argparse
import hashlib
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

PARTS = ("network", "scans", "render", "behaviour")


def timed(owner, name: str, part: str, spent: dict) -> None:
    """Wrap ``owner.name`` so that its wall time is added to ``spent[part]``."""
    inner = getattr(owner, name)

    def wrapper(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return inner(*args, **kwargs)
        finally:
            spent[part] += time.perf_counter() - t0

    setattr(owner, name, wrapper)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--field", default="paper-sugar-beet")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--corner", default="S1")
    ap.add_argument("--seconds", type=float, default=120.0, help="simulated seconds after Start")
    ap.add_argument("--weights", default=None, help="another ONNX network (default: the shipped one)")
    ap.add_argument("--hash", default=None, metavar="FILE", help="write each rendered frame's SHA-256 to FILE")
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    import os

    import cv2

    if a.weights:
        os.environ["ROWNAV_WEIGHTS"] = a.weights
    cv2.setNumThreads(1)
    from harness.fields import BENCH_FIELDS
    from navigator.behaviour.field import FieldNavigator
    from navigator.core.messages import Mode, Start
    from navigator.evaluate.report import emit_report, new_report
    from navigator.perception import pipeline
    from navigator.perception.segment import RowSegmenter
    from navigator.robot.sim.render import FieldRenderer
    from navigator.runtime.session import sim_session

    spent = dict.fromkeys(PARTS, 0.0)
    hashes: list[str] = []
    frames = [0]
    timed(RowSegmenter, "__call__", "network", spent)
    timed(pipeline, "analyse_mask", "scans", spent)
    timed(FieldNavigator, "step", "behaviour", spent)
    render = FieldRenderer.render

    def render_and_hash(self, *args, **kwargs):
        t0 = time.perf_counter()
        out = render(self, *args, **kwargs)
        spent["render"] += time.perf_counter() - t0
        frames[0] += 1
        if a.hash:
            hashes.append(hashlib.sha256(out.rgb.tobytes() + out.depth.tobytes()).hexdigest())
        return out

    FieldRenderer.render = render_and_hash
    field = BENCH_FIELDS.get(a.field, a.field)
    s = sim_session(field, a.seed, a.corner)
    s.navigator.submit(Start(source="profile"))
    t0 = time.perf_counter()
    st = s.navigator.run_lockstep(a.seconds, lambda st: st.mode in (Mode.DONE, Mode.FAULT, Mode.PAUSED))
    wall = time.perf_counter() - t0
    frames = max(1, frames[0])
    per = {k: round(1000 * v / frames, 2) for k, v in spent.items()}
    per["rest"] = round(1000 * (wall - sum(spent.values())) / frames, 2)
    report = new_report(benchmark="profile_loop", field=a.field, seed=a.seed, corner=a.corner, weights=a.weights or "shipped")
    report |= {"sim_seconds": a.seconds, "wall_s": round(wall, 2), "frames": frames, "mode": st.mode.value, "ms_per_frame": per}
    report["share"] = {k: round(v / max(1e-9, sum(per.values())), 3) for k, v in per.items()}
    if a.hash:
        Path(a.hash).write_text("\n".join(hashes) + "\n")
    emit_report(report, a.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
