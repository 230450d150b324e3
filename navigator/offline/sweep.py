"""Sweeps: many trials, one per (field, seed, corner), as Ray tasks, and what they say together.

A trial is ``rownav trial`` for one corner; its summary (the keys of ``rownav trial --json``)
is written to ``DIR/trials/<key>/trial.json`` as soon as it finishes, so a sweep that is
stopped resumes where it stopped. What the sweep writes from those summaries is pure:
``sweep.csv`` (one row a trial), ``sweep.json`` (per field: coverage mean, minimum, 5th
percentile, the share of trials at 100 %, switching, damage, and the failures grouped by
cause) and ``sweep.png`` (the coverage of each field's trials). Locally Ray uses this
machine's cores; given an address it runs on that cluster (where rownav is installed).
"""

from __future__ import annotations

import csv
import json
import math
import os
import signal
import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path


class SweepError(ValueError):
    """A sweep that cannot run as asked: one line for the user."""


@dataclass(frozen=True)
class TrialTask:
    field: str  # a preset name or a FieldConfig TOML
    seed: int
    corner: str
    look: str = "stylised"

    @property
    def field_name(self) -> str:
        return Path(self.field).stem if self.field.endswith(".toml") else self.field

    @property
    def key(self) -> str:
        look = "" if self.look == "stylised" else f"-{self.look}"
        return f"{self.field_name}-s{self.seed}-{self.corner}{look}"


def parse_seeds(text: str) -> list[int]:
    """``0-49``, ``3``, ``0,2,5-7``: the seeds, in order, each once."""
    seeds: list[int] = []
    for part in (p.strip() for p in text.split(",")):
        if not part:
            continue
        lo_hi = part.split("-", 1) if "-" in part[1:] else [part, part]
        try:
            lo, hi = int(lo_hi[0]), int(lo_hi[1])
        except ValueError:
            raise SweepError(f"--seeds: {part!r} is not a seed or a range like 0-49") from None
        if hi < lo:
            raise SweepError(f"--seeds: {part!r} runs backwards")
        seeds.extend(range(lo, hi + 1))
    if not seeds or any(s < 0 for s in seeds):
        raise SweepError("--seeds needs at least one seed, none negative (e.g. 0-49)")
    return list(dict.fromkeys(seeds))


def parse_corners(text: str) -> list[str]:
    from navigator.offline.trial import CORNERS

    if text == "all":
        return list(CORNERS)
    corners = [c.strip().upper() for c in text.split(",") if c.strip()]
    bad = [c for c in corners if c not in CORNERS]
    if bad or not corners:
        raise SweepError(f"--corners: {', '.join(bad) or 'none given'}: choose from {', '.join(CORNERS)} or all")
    return list(dict.fromkeys(corners))


def plan(fields: Iterable[str], seeds: Iterable[int], corners: Iterable[str], look: str = "stylised") -> list[TrialTask]:
    from navigator.robot.sim.render import LOOKS

    if look not in LOOKS:
        raise SweepError(f"--look {look!r}: the renderer has {', '.join(LOOKS)}")
    return [TrialTask(f, s, c, look) for f in fields for s in seeds for c in corners]


def run_task(task: TrialTask, record_failures: bool = False) -> tuple[dict, dict[str, bytes]]:
    """One trial, in a scratch folder of whichever machine runs it: its summary row and, for a
    trial that fell short, its files (the trajectory plot, the recording if asked) as bytes for
    the sweep's folder. A trial that cannot run (a field the robot does not fit) is a row with
    its error, never a failed sweep."""
    import tempfile

    from navigator.offline.trial import TrialError, TrialOptions, run_trial
    from navigator.robot.sim.field import FieldConfigError

    t0 = time.perf_counter()
    files: dict[str, bytes] = {}
    with tempfile.TemporaryDirectory(prefix="rownav-sweep-") as tmp:
        folder = Path(tmp)
        try:
            opts = TrialOptions(
                field=task.field, seed=task.seed, corners=(task.corner,), out=folder, record=record_failures, jobs=1, look=task.look
            )
            row = dict(run_trial(opts).summary)
            row["error"] = None
        except (TrialError, FieldConfigError) as exc:
            row = {"field": task.field_name, "seed": task.seed, "corners": [task.corner], "error": str(exc)}
        except Exception as exc:  # noqa: BLE001  one trial that breaks is reported with its cause, the sweep goes on
            row = {"field": task.field_name, "seed": task.seed, "corners": [task.corner], "error": f"{type(exc).__name__}: {exc}"}
        row.update(key=task.key, field=task.field_name, corner=task.corner, look=task.look, wall_seconds=time.perf_counter() - t0)
        row.pop("plot", None)
        row.get("options", {}).pop("out", None)  # the worker's scratch folder, gone
        if is_failure(row):
            for p in [folder / "trajectories.png", *sorted(folder.glob("*.rrd"))]:
                if p.is_file():
                    files[p.name] = p.read_bytes()
        row["recordings"] = [n for n in files if n.endswith(".rrd")]
        row["trajectory_png"] = "trajectories.png" if "trajectories.png" in files else None
    return row, files


def save_trial(out: Path, row: dict, files: dict[str, bytes]) -> None:
    """A finished trial into the sweep's folder: its files first, its summary last (what
    resuming looks for), so a trial cut off while saving is run again."""
    folder = out / "trials" / row["key"]
    folder.mkdir(parents=True, exist_ok=True)
    for name, data in files.items():
        (folder / Path(name).name).write_bytes(data)
    tmp = folder / "trial.json.tmp"
    tmp.write_text(json.dumps(row, default=_json_default) + "\n")
    tmp.replace(folder / "trial.json")


def is_failure(row: dict) -> bool:
    return bool(row.get("error")) or (row.get("coverage_pct") or 0.0) < 100.0 or (row.get("crop_damage") or 0) > 0


def finished(out: Path, task: TrialTask) -> dict | None:
    """A trial already run in ``out`` (resuming): its summary, or None."""
    p = out / "trials" / task.key / "trial.json"
    try:
        row = json.loads(p.read_text())
    except (OSError, ValueError):
        return None
    return row if isinstance(row, dict) and row.get("key") == task.key else None


def _json_default(o):
    from navigator.evaluate.trial import json_default

    return json_default(o)


# -- what the trials say together (pure) ------------------------------------------------------------------


def percentile(values: list[float], q: float) -> float:
    """The q-th percentile with linear interpolation (NumPy's default)."""
    s = sorted(values)
    if not s:
        return math.nan
    k = (len(s) - 1) * q / 100
    lo, hi = math.floor(k), math.ceil(k)
    return s[lo] + (s[hi] - s[lo]) * (k - lo)


def failure_cause(row: dict) -> list[str]:
    """Why a trial fell short, by cause (not by seed): its error, its switch failures, its
    corner's end, crop damage."""
    if row.get("error"):
        return [f"could not run: {row['error']}"]
    causes = [f["cause"] for f in row.get("failures") or [] if f.get("cause")]
    for o in (row.get("outcomes") or {}).values():
        if o.get("outcome") != "done" and o.get("cause") and o["cause"] not in causes:
            causes.append(o["cause"])
    if (row.get("crop_damage") or 0) > 0:
        causes.append("crop damage")
    if not causes and (row.get("coverage_pct") or 0) < 100:
        causes.append("rows missed without a failed switch")
    return causes


def aggregate(rows: list[dict]) -> dict:
    """Per field: coverage (mean, min, p5), the share of trials at 100 %, switching, damage and
    the failures grouped by cause with the trials that show them."""
    fields: dict[str, list[dict]] = {}
    for r in rows:
        fields.setdefault(r["field"], []).append(r)
    out = {}
    for name, rs in sorted(fields.items()):
        ran = [r for r in rs if not r.get("error")]
        cov = [float(r["coverage_pct"]) for r in ran]
        switches = sum(int(r.get("switches") or 0) for r in ran)
        ok = sum(round((r.get("switch_success_pct") or 0) * (r.get("switches") or 0) / 100) for r in ran)
        causes: dict[str, list[str]] = {}
        for r in rs:
            if is_failure(r):
                for c in failure_cause(r):
                    causes.setdefault(c, []).append(r["key"])
        out[name] = {
            "trials": len(rs),
            "trials_run": len(ran),
            "seeds": sorted({r["seed"] for r in rs}),
            "coverage_mean_pct": round(sum(cov) / len(cov), 2) if cov else None,
            "coverage_min_pct": round(min(cov), 2) if cov else None,
            "coverage_p5_pct": round(percentile(cov, 5), 2) if cov else None,
            "share_at_100_pct": round(100 * sum(1 for c in cov if c >= 100.0) / len(cov), 1) if cov else None,
            "switches": switches,
            "switch_success_pct": round(100 * ok / switches, 2) if switches else None,
            "crop_damage": sum(int(r.get("crop_damage") or 0) for r in ran),
            "trials_with_damage": sum(1 for r in ran if (r.get("crop_damage") or 0) > 0),
            "failures": [{"cause": c, "trials": ks} for c, ks in sorted(causes.items(), key=lambda kv: -len(kv[1]))],
        }
    return out


CSV_SCALARS = (
    "key",
    "field",
    "seed",
    "corner",
    "look",
    "error",
    "rows_total",
    "rows_traversed",
    "coverage_pct",
    "overlap_pct",
    "overlapped_rows",
    "switches",
    "switch_success_pct",
    "xte_median_cm",
    "xte_mean_cm",
    "heading_median_deg",
    "heading_mean_deg",
    "crop_damage",
    "interventions",
    "takeovers",
    "damage_unalerted",
    "sim_seconds",
    "wall_seconds",
    "trajectory_png",
)
CSV_NESTED = ("corners", "outcomes", "warnings", "alerts", "transitions", "failures", "recordings", "paper", "options")  # as JSON text


def write_csv(rows: list[dict], path: Path) -> None:
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(CSV_SCALARS + CSV_NESTED))
        w.writeheader()
        for r in sorted(rows, key=lambda r: r["key"]):
            line = {k: r.get(k) for k in CSV_SCALARS}
            line.update({k: json.dumps(r.get(k), default=_json_default) for k in CSV_NESTED})
            w.writerow(line)


def plot_coverage(summary: dict, rows: list[dict], path: Path) -> None:
    """Each field's trials, coverage per trial (a dot each, jittered), with the mean."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    names = list(summary)
    fig, ax = plt.subplots(figsize=(max(5, 1.3 * len(names) + 2), 4), dpi=110)
    rng = np.random.default_rng(0)
    for i, name in enumerate(names):
        cov = [r["coverage_pct"] for r in rows if r["field"] == name and not r.get("error")]
        if cov:
            ax.scatter(i + rng.uniform(-0.18, 0.18, len(cov)), cov, s=14, alpha=0.7, color="#2e8b57")
            ax.hlines(np.mean(cov), i - 0.3, i + 0.3, color="#d62728", lw=2)
        n = summary[name]
        ax.annotate(
            f"n={n['trials']}\n{n['share_at_100_pct'] if n['share_at_100_pct'] is not None else '-'} % full",
            (i, 0),
            ha="center",
            va="bottom",
            fontsize=8,
        )
    ax.set_xticks(range(len(names)), names, rotation=20)
    ax.set_ylim(-2, 103)
    ax.set_ylabel("coverage per trial (%)")
    ax.set_title("rownav sweep: coverage per field (red: mean)")
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def write_outputs(rows: list[dict], out: Path, meta: dict) -> dict:
    summary = aggregate(rows)
    write_csv(rows, out / "sweep.csv")
    doc = {**meta, "fields": summary}
    (out / "sweep.json").write_text(json.dumps(doc, indent=1, default=_json_default) + "\n")
    plot_coverage(summary, rows, out / "sweep.png")
    return doc


# -- on Ray (the edge) -----------------------------------------------------------------------------------


# Ray swaps a loopback node address for the machine's own one unless multi-node clusters are off
# (its switch for Windows and macOS); a local sweep is one node, so off puts every Ray server on 127.0.0.1
LOCAL_RAY_ENV = {"RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0"}


def import_ray(address: str | None):
    """Ray, with its usage reports off and, for a local sweep (no ``address``), on loopback only.

    Ray reads these variables when it is first imported, so a process that imported Ray earlier
    keeps its setting; ``rownav sweep`` imports it here first."""
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")  # Ray reports usage to the internet unless told not to
    if not address:
        os.environ.update(LOCAL_RAY_ENV)
    import ray

    return ray


def start_ray(ray, address: str | None, num_cpus: int | None, dashboard: bool) -> None:
    """Connect to the cluster at ``address`` (``ray://HOST:PORT`` or a GCS ``HOST:PORT``), or start
    a local Ray on loopback; one line (SweepError) when neither works."""
    import warnings

    try:
        with warnings.catch_warnings():  # Ray's own warning repeats what the one line says
            warnings.simplefilter("ignore", UserWarning)
            if address:
                ray.init(address=address, include_dashboard=dashboard, log_to_driver=False)
            else:
                # "local": a Ray of its own, never a cluster that `ray start` once left in /tmp/ray
                ray.init(address="local", num_cpus=num_cpus, include_dashboard=dashboard, _node_ip_address="127.0.0.1", log_to_driver=False)
    except Exception as exc:  # Ray's errors at start-up are ConnectionError, ValueError, TimeoutError or bare Exception
        where = f"the Ray cluster at {address}" if address else "a local Ray"
        raise SweepError(f"could not start {where}: {ray_reason(exc)}") from None


def ray_reason(exc: BaseException) -> str:
    """Ray's start-up error in one line: its first line, and the last one where the first is
    only a heading (a client's "Initialization failure from server:" then the server's traceback)."""
    lines = [ln.strip() for ln in str(exc).strip().splitlines() if ln.strip()]
    if not lines:
        return type(exc).__name__
    first, last = lines[0], lines[-1]
    return f"{first} {last}" if first.endswith(":") and last != first else first


def as_interrupt(signum: int):
    """Make ``signum`` end the sweep as Ctrl-C does (the finished trials are written); the handler
    it replaces, or None off the main thread, where no handler can be set."""
    if threading.current_thread() is not threading.main_thread():
        return None

    def interrupt(signum, frame) -> None:
        raise KeyboardInterrupt

    return signal.signal(signum, interrupt)


def run_sweep(
    tasks: list[TrialTask],
    out: Path,
    address: str | None = None,
    num_cpus: int | None = None,
    record_failures: bool = False,
    dashboard: bool = False,
    progress: Callable[[int, int, float], None] | None = None,
) -> dict:
    """Run what is not finished yet in ``out`` as Ray tasks, then write the sweep's files.

    Interrupted (Ctrl-C, or SIGTERM once Ray is up), it still writes them for the trials
    finished so far, with ``missing`` counting the rest: running it again finishes those."""
    ray = import_ray(address)
    out.mkdir(parents=True, exist_ok=True)
    done = {t.key: r for t in tasks if (r := finished(out, t)) is not None}
    todo = [t for t in tasks if t.key not in done]
    rows = list(done.values())
    t0 = time.monotonic()
    ran = 0
    if todo:
        start_ray(ray, address, num_cpus, dashboard)
        previous = as_interrupt(signal.SIGTERM)  # after ray.init, which sets a SIGTERM handler of its own
        try:
            remote = ray.remote(num_cpus=1)(run_task)
            pending = {remote.remote(t, record_failures): t for t in todo}
            while pending:
                ready, _ = ray.wait(list(pending), num_returns=1)
                for ref in ready:
                    task = pending.pop(ref)
                    try:
                        row, files = ray.get(ref)
                        save_trial(out, row, files)
                    except Exception as exc:  # noqa: BLE001  a worker lost: the trial is reported (and run again on resuming)
                        row = {"key": task.key, "field": task.field_name, "seed": task.seed, "corner": task.corner, "look": task.look}
                        row["error"] = f"the Ray task failed: {type(exc).__name__}: {exc}"
                    rows.append(row)
                    ran += 1
                    if progress is not None:
                        progress(len(todo) - len(pending), len(todo), time.monotonic() - t0)
        except KeyboardInterrupt:
            pass  # the trials in flight are dropped; the finished ones are saved, and summed below
        finally:
            if previous is not None:
                signal.signal(signal.SIGTERM, previous)
            ray.shutdown()
    meta = {
        "trials": len(tasks),
        "resumed": len(done),
        "ran": ran,
        "missing": len(todo) - ran,
        "wall_seconds": round(time.monotonic() - t0, 1),
    }
    return write_outputs(rows, out, meta)
