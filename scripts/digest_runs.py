#!/usr/bin/env python
"""The refactoring oracle: a digest of every step of whole simulated runs, to compare before and
after a change that must not change behaviour.

    python scripts/digest_runs.py --set full --out /tmp/before.json [--jobs 2]
    python scripts/digest_runs.py --compare /tmp/before.json /tmp/after.json

Each case is a field, a seed, a corner and a look, some with sensor faults injected and some with
an operator's commands at given robot times (pause, resume, takeover, teleop, release). A step's
digest covers what the navigator decided and where the robot went: the true, estimated and
odometry poses, the command, mode, behaviour, switch state, row, rows done, direction and its
source, every perception figure, the planned path, the event, warning, cause and sensor fault.
Each run also keeps its events with their times and the plants damaged. ``--compare`` names the
first step where two runs part.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

HERE = Path(__file__).resolve().parent
STATE_KEYS = ("t", "frame", "mode", "behaviour", "fsm_state", "row_index", "rows_done", "direction", "direction_source", "pose",
              "pose_odom", "pose_true", "cmd", "perception", "event", "warning", "cause", "manual_by", "planned_path",
              "sensor_fault")  # fmt: skip
FIELDS = ("paper-sugar-beet", "weedy", "gappy", "curved", str(HERE / "fields" / "narrow-short.toml"),
          str(HERE / "fields" / "wide-long.toml"), str(HERE / "fields" / "long-rows.toml"), "tramlines")  # fmt: skip
CORNERS = ("S1", "S2", "S3", "S4")
# an operator in the loop: a pause, a takeover with a few teleop commands, and their ends (robot seconds after Start)
OPERATOR = (
    (10.0, {"type": "pause"}),
    (12.0, {"type": "resume"}),
    (21.0, {"type": "takeover", "source": "anna"}),  # on tiny: in the headland manoeuvre
    (21.1, {"type": "teleop", "source": "anna", "v": 0.1, "w": 0.05}),
    (21.5, {"type": "teleop", "source": "anna", "v": 0.1, "w": -0.05}),
    (23.0, {"type": "release", "source": "anna"}),
    (60.0, {"type": "takeover", "source": "anna"}),
    (60.1, {"type": "teleop", "source": "anna", "v": 0.1, "w": 0.05}),
    (62.0, {"type": "release", "source": "anna"}),
)


def case_sets() -> dict[str, list[dict]]:
    seeds0 = [{"field": f, "seed": 0, "corner": c} for f in FIELDS for c in CORNERS]
    seeds = [{"field": "tiny", "seed": s, "corner": c} for s in range(5) for c in CORNERS] + [
        {"field": "paper-sugar-beet", "seed": 11, "corner": "S2"},
        {"field": "paper-sugar-beet", "seed": 3, "corner": "S3"},
        {"field": "gappy", "seed": 1, "corner": "S3"},
        {"field": "gappy", "seed": 2, "corner": "S1"},
        {"field": "curved", "seed": 2, "corner": "S2"},
        {"field": "weedy", "seed": 3, "corner": "S4"},
        {"field": FIELDS[4], "seed": 4, "corner": "S1"},
        {"field": FIELDS[5], "seed": 1, "corner": "S2"},
        {"field": FIELDS[6], "seed": 2, "corner": "S3"},
        {"field": "tramlines", "seed": 1, "corner": "S4"},
    ]
    looks = [{"field": "tiny", "seed": 0, "corner": c, "look": "real"} for c in CORNERS] + [
        {"field": "weedy", "seed": 0, "corner": "S4", "look": "real"},
        {"field": "tramlines", "seed": 2, "corner": "S2", "look": "real"},
    ]
    options = [
        {
            "field": "tiny",
            "seed": 1,
            "corner": "S1",
            "faults": "black@10+2,depth-nan@40+1,odom-frozen@70+1",
            "commands": "resume-after-pause",
        },
        {"field": "tiny", "seed": 2, "corner": "S2", "faults": "no-frames@35+0.3,saturated@90+0.3,wrong-size@120+0.3"},
        {"field": "tiny", "seed": 0, "corner": "S3", "commands": "operator"},
        {"field": "gappy", "seed": 0, "corner": "S2", "commands": "operator"},
        {"field": "tiny", "seed": 3, "corner": "S1", "rows": 3, "direction": "left"},
        {"field": "tiny", "seed": 4, "corner": "S4", "direction": "right"},
    ]
    quick = [{"field": "tiny", "seed": 0, "corner": c} for c in CORNERS] + options[:3]
    return {"quick": quick, "seeds0": seeds0, "seeds": seeds, "looks": looks, "options": options,
            "full": options + seeds + looks + seeds0}  # fmt: skip


def case_name(c: dict) -> str:
    parts = [Path(c["field"]).stem, f"s{c['seed']}", c["corner"]]
    for k in ("look", "faults", "commands", "rows", "direction"):
        if c.get(k) is not None:
            parts.append(f"{k}={c[k]}")
    return " ".join(parts)


def _commands(c: dict) -> list[tuple[float, dict]]:
    if c.get("commands") == "operator":
        return list(OPERATOR)
    if c.get("commands") == "resume-after-pause":  # a lasting fault pauses the run; the operator resumes
        return [(t, {"type": "resume"}) for t in (25.0, 45.0, 75.0)]
    return []


def _session(c: dict):
    try:
        from navigator.runtime.session import sim_session
    except ImportError:
        from navigator.runtime.session import sim_session
    s = sim_session(c["field"], c["seed"], c["corner"], (320, 240), 10.0, c.get("direction"), c.get("rows"), look=c.get("look", "stylised"))
    if c.get("faults"):
        try:
            from navigator.robot.sim.faults import parse_faults, with_faults
        except ImportError:
            from navigator.robot.sim.faults import parse_faults, with_faults
        with_faults(s.navigator.robot, parse_faults(c["faults"]))
    return s


def run_case(c: dict) -> dict:
    """One whole run on the simulated clock, a digest a step."""
    import cv2

    from navigator.core.messages import Mode, Start, parse_command

    cv2.setNumThreads(1)
    wall0 = time.perf_counter()
    s = _session(c)
    nav, world = s.navigator, s.world
    cfg = world.field.config
    max_t = cfg.rows * (cfg.row_length / 0.3 * 2.0 + 60.0) + 60.0
    pending = _commands(c)
    advance = nav.robot.link.advance if hasattr(nav.robot, "link") else nav.robot.advance  # (before the robot kinds: advance)
    nav.submit(Start(source="digest"))
    t0 = nav.robot.clock.now()
    steps: list[str] = []
    chain = hashlib.sha256()
    while True:
        while pending and nav.robot.clock.now() - t0 >= pending[0][0] - 1e-9:
            nav.submit(parse_command(pending.pop(0)[1]))
        state = nav.step()
        d = state.model_dump(mode="json")
        text = json.dumps({k: d.get(k) for k in STATE_KEYS}, sort_keys=True)
        h = hashlib.sha256(text.encode()).hexdigest()[:12]
        steps.append(h)
        chain.update(h.encode())
        if state.mode in (Mode.DONE, Mode.FAULT, Mode.IDLE, Mode.ESTOP):
            break
        if nav.robot.clock.now() - t0 > max_t:
            break
        advance(nav.config.period)
    return {
        "case": case_name(c),
        "steps": len(steps),
        "digest": chain.hexdigest(),
        "final": {"mode": state.mode.value, "cause": state.cause, "t": state.t, "rows_done": state.rows_done},
        "damaged": sorted([int(i), int(j)] for i, j in world.damaged),
        "events": [[round(float(t), 4), e.text] for t, e in nav.events],
        "step_digests": steps,
        "wall_s": round(time.perf_counter() - wall0, 1),
    }


def compare(a_path: str, b_path: str) -> int:
    a = {r["case"]: r for r in json.loads(Path(a_path).read_text())["runs"]}
    b = {r["case"]: r for r in json.loads(Path(b_path).read_text())["runs"]}
    bad = 0
    for name in a:
        if name not in b:
            continue
        ra, rb = a[name], b[name]
        same = all(ra[k] == rb[k] for k in ("digest", "steps", "damaged", "events", "final"))
        if same:
            print(f"same  {name}: {ra['steps']} steps")
            continue
        bad += 1
        first = next((i for i, (x, y) in enumerate(zip(ra["step_digests"], rb["step_digests"])) if x != y), None)
        print(f"DIFF  {name}: steps {ra['steps']} vs {rb['steps']}, first differing step {first}, final {ra['final']} vs {rb['final']}")
    missing = [n for n in a if n not in b]
    print(f"{len(a) - len(missing) - bad} same, {bad} different, {len(missing)} not in the second file")
    return 1 if bad else 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", default="quick", choices=sorted(case_sets()), help="which cases to run")
    ap.add_argument("--out", help="write the digests here")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--compare", nargs=2, metavar=("BEFORE", "AFTER"), help="compare two digest files")
    args = ap.parse_args()
    if args.compare:
        return compare(*args.compare)
    if not args.out:
        ap.error("--out is needed")
    cases = case_sets()[args.set]
    runs = []
    import multiprocessing as mp

    with ProcessPoolExecutor(max_workers=args.jobs, mp_context=mp.get_context("spawn")) as ex:
        for r in ex.map(run_case, cases):
            print(f"{r['case']}: {r['steps']} steps, {r['final']['mode']}, {r['wall_s']} s", flush=True)
            runs.append(r)
            Path(args.out).write_text(json.dumps({"set": args.set, "runs": runs}) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
