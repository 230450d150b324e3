"""Sweeps (issue 21): the figures many trials give together, and `rownav sweep` on a local Ray
(2 CPUs, loopback only): complete CSV and JSON, a resumed sweep that runs nothing again, and a
trial that cannot run reported, not fatal."""

from __future__ import annotations

import csv
import json
import os

import pytest

from navigator.offline.sweep import SweepError, TrialTask, aggregate, parse_corners, parse_seeds, percentile, plan, write_csv
from tests.helpers.built import loopback


def test_seeds_and_corners_are_parsed_and_bad_ones_refused():
    assert parse_seeds("0-3,7,2") == [0, 1, 2, 3, 7]
    assert parse_seeds("5") == [5]
    for bad in ("3-1", "x", "", "-2"):
        with pytest.raises(SweepError):
            parse_seeds(bad)
    assert parse_corners("all") == ["S1", "S2", "S3", "S4"] and parse_corners("s2,S1") == ["S2", "S1"]
    with pytest.raises(SweepError):
        parse_corners("S5")
    with pytest.raises(SweepError, match="the renderer has stylised, real"):
        plan(["tiny"], [0], ["S1"], look="photo")
    assert [t.key for t in plan(["tiny"], [0], ["S1"], look="real")] == ["tiny-s0-S1-real"]  # never resumed as a stylised one
    assert [t.key for t in plan(["tiny", "scripts/fields/wide-long.toml"], [0], ["S1"])] == ["tiny-s0-S1", "wide-long-s0-S1"]


def row(field, seed, corner, cov, switches=4, ok_pct=100.0, damage=0, failures=(), error=None):
    return {
        "key": TrialTask(field, seed, corner).key,
        "field": field,
        "seed": seed,
        "corner": corner,
        "coverage_pct": cov,
        "switches": switches,
        "switch_success_pct": ok_pct,
        "crop_damage": damage,
        "failures": [{"corner": corner, "row": 2, "cause": c} for c in failures],
        "outcomes": {corner: {"outcome": "done", "cause": "field complete"}},
        "error": error,
    }


def test_the_figures_together_group_failures_by_cause():
    rows = [row("gappy", s, "S1", 100.0) for s in range(18)]
    rows += [row("gappy", 18, "S1", 75.0, ok_pct=75.0, failures=["skipped to row 4 instead of row 3"])]
    rows += [row("gappy", 19, "S2", 75.0, ok_pct=75.0, failures=["skipped to row 4 instead of row 3"], damage=3)]
    rows += [row("narrow", 0, "S1", None, switches=0, error="field 'narrow': row spacing 0.30 m is too narrow")]
    s = aggregate(rows)
    g = s["gappy"]
    assert g["trials"] == 20 and g["coverage_mean_pct"] == 97.5 and g["coverage_min_pct"] == 75.0
    assert g["share_at_100_pct"] == 90.0 and g["coverage_p5_pct"] == pytest.approx(percentile([100.0] * 18 + [75.0] * 2, 5))
    assert g["switches"] == 80 and g["switch_success_pct"] == 97.5
    assert g["crop_damage"] == 3 and g["trials_with_damage"] == 1
    causes = {f["cause"]: f["trials"] for f in g["failures"]}
    assert causes["skipped to row 4 instead of row 3"] == ["gappy-s18-S1", "gappy-s19-S2"] and causes["crop damage"] == ["gappy-s19-S2"]
    n = s["narrow"]
    assert n["trials"] == 1 and n["trials_run"] == 0 and n["coverage_mean_pct"] is None
    assert n["failures"][0]["cause"].startswith("could not run: field 'narrow'")


def test_the_csv_has_a_row_per_trial_with_the_trial_keys(tmp_path):
    rows = [row("tiny", 0, "S1", 100.0), row("tiny", 1, "S1", 50.0, failures=["x"])]
    write_csv(rows, tmp_path / "sweep.csv")
    got = list(csv.DictReader((tmp_path / "sweep.csv").open()))
    assert [r["key"] for r in got] == ["tiny-s0-S1", "tiny-s1-S1"]
    assert {"coverage_pct", "switch_success_pct", "crop_damage", "xte_median_cm", "outcomes", "failures", "corner", "error"} <= set(got[0])
    assert json.loads(got[1]["failures"])[0]["cause"] == "x"


@pytest.fixture(scope="module")
def ray_sweep(tmp_path_factory):
    pytest.importorskip("ray", reason="the sweep runs on Ray (pip install 'ray>=2.40')")
    from navigator.cli import main

    out = tmp_path_factory.mktemp("sweep")
    narrow = out.parent / "narrow.toml"
    narrow.write_text('name = "narrow"\nrow_spacing = 0.30\nrows = 4\n')
    os.environ["RAY_USAGE_STATS_ENABLED"] = "0"
    argv = ["sweep", "--fields", f"tiny,{narrow}", "--seeds", "0-1", "--corners", "S1,S2", "--cpus", "2", "--out", str(out), "--quiet"]
    assert main(argv) == 0
    return out, argv


def test_a_sweep_on_local_ray_writes_every_trial(ray_sweep):
    out, _ = ray_sweep
    rows = list(csv.DictReader((out / "sweep.csv").open()))
    assert sorted(r["key"] for r in rows) == sorted(f"{f}-s{s}-{c}" for f in ("tiny", "narrow") for s in (0, 1) for c in ("S1", "S2"))
    doc = json.loads((out / "sweep.json").read_text())
    assert doc["trials"] == 8 and doc["ran"] == 8 and doc["resumed"] == 0
    tiny = doc["fields"]["tiny"]
    assert tiny["trials"] == tiny["trials_run"] == 4 and tiny["coverage_mean_pct"] is not None and tiny["seeds"] == [0, 1]
    assert {"coverage_min_pct", "coverage_p5_pct", "share_at_100_pct", "switch_success_pct", "crop_damage", "failures"} <= set(tiny)
    narrow = doc["fields"]["narrow"]  # the robot does not fit: reported per trial, the sweep went on
    assert narrow["trials_run"] == 0 and "too narrow" in narrow["failures"][0]["cause"] and len(narrow["failures"][0]["trials"]) == 4
    assert (out / "sweep.png").stat().st_size > 1000
    for r in rows:  # a trial below 100 % keeps its trajectory plot; a clean one only its summary
        files = {p.name for p in (out / "trials" / r["key"]).iterdir()}
        short = r["error"] or float(r["coverage_pct"]) < 100
        assert ("trajectories.png" in files) == bool(short and not r["error"]), (r["key"], files)


def test_a_resumed_sweep_runs_nothing_again(ray_sweep):
    from navigator.cli import main

    out, argv = ray_sweep
    stamps = {p: p.stat().st_mtime_ns for p in (out / "trials").glob("*/trial.json")}
    assert main(argv) == 0
    doc = json.loads((out / "sweep.json").read_text())
    assert doc["ran"] == 0 and doc["resumed"] == 8
    assert {p: p.stat().st_mtime_ns for p in (out / "trials").glob("*/trial.json")} == stamps


def test_ray_that_cannot_start_is_one_line(monkeypatch, capsys, tmp_path):
    ray = pytest.importorskip("ray", reason="the sweep runs on Ray (pip install 'ray>=2.40')")
    from navigator.cli import main

    def refuse(*args, **kwargs):
        raise ConnectionError("ray client connection timeout\nmore lines of Ray's own")

    monkeypatch.setattr(ray, "init", refuse)
    argv = ["sweep", "--fields", "tiny", "--seeds", "0", "--corners", "S1", "--out", str(tmp_path / "s"), "--quiet"]
    assert main([*argv, "--address", "ray://127.0.0.1:9"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["rownav: error: could not start the Ray cluster at ray://127.0.0.1:9: ray client connection timeout"]
    assert main(argv) == 2
    assert "could not start a local Ray" in capsys.readouterr().err


def test_ray_reason_keeps_the_server_side_cause():
    from navigator.offline.sweep import ray_reason

    trace = "Traceback (most recent call last):\n  File x\nRuntimeError: Starting Ray client server failed.\n"
    server = ConnectionAbortedError("Initialization failure from server:\n" + trace)
    assert ray_reason(server) == "Initialization failure from server: RuntimeError: Starting Ray client server failed."
    assert ray_reason(TimeoutError("")) == "TimeoutError"


def test_a_local_sweep_ray_listens_on_loopback_only():
    """Every Ray server a local sweep starts (GCS, raylet, agents, workers) listens on 127.0.0.1:
    Ray alone would swap the loopback address it is given for the machine's own."""
    pytest.importorskip("ray", reason="the sweep runs on Ray (pip install 'ray>=2.40')")
    import subprocess
    import sys
    from pathlib import Path

    from navigator.offline.sweep import LOCAL_RAY_ENV

    probe = (
        "import json, psutil\n"
        "from navigator.offline.sweep import import_ray, start_ray\n"
        "ray = import_ray(None)\n"
        "start_ray(ray, None, 1, False)\n"
        "ray.get(ray.remote(lambda: 1).remote())\n"  # a worker is up too
        "seen = set()\n"
        "for p in psutil.Process().children(recursive=True):\n"
        "    try:\n"
        "        conns = p.net_connections(kind='inet')\n"
        "    except psutil.Error:\n"
        "        continue\n"
        "    seen |= {(p.name(), c.laddr.ip) for c in conns if c.status == psutil.CONN_LISTEN}\n"
        "node = ray.nodes()[0]['NodeManagerAddress']\n"
        "ray.shutdown()\n"
        "print(json.dumps({'node': node, 'listening': sorted(seen)}))\n"
    )
    env = {k: v for k, v in os.environ.items() if k not in LOCAL_RAY_ENV}  # as a user's shell has it
    root = Path(__file__).resolve().parent.parent
    r = subprocess.run([sys.executable, "-c", probe], cwd=root, env=env, capture_output=True, text=True, timeout=180)
    assert r.returncode == 0, r.stderr[-2000:]
    found = json.loads(r.stdout.strip().splitlines()[-1])
    assert found["node"] == "127.0.0.1"
    assert found["listening"], "no Ray server found listening"
    assert all(loopback(ip) for _, ip in found["listening"]), found["listening"]


def test_an_interrupted_sweep_writes_what_it_finished(tmp_path):
    """SIGTERM (as Ctrl-C) mid-sweep: the finished trial is summed in sweep.json with the rest
    counted as missing, and the exit code is 130 (resuming is tested above)."""
    pytest.importorskip("ray", reason="the sweep runs on Ray (pip install 'ray>=2.40')")
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    out = tmp_path / "s"
    argv = ["sweep", "--fields", "tiny", "--seeds", "0-1", "--corners", "S1", "--cpus", "1", "--out", str(out), "--quiet"]
    cmd = [sys.executable, "-m", "navigator.cli", *argv]
    proc = subprocess.Popen(cmd, cwd=root, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        t0 = time.monotonic()
        while not list((out / "trials").glob("*/trial.json")):  # one Ray worker: the trials run one after the other
            assert proc.poll() is None and time.monotonic() - t0 < 300, proc.stderr.read() if proc.poll() is not None else "no trial"
            time.sleep(0.5)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 130, err[-2000:]
    assert "interrupted, 1 trial missing" in err
    doc = json.loads((out / "sweep.json").read_text())
    assert (doc["trials"], doc["ran"], doc["missing"]) == (2, 1, 1)
    assert doc["fields"]["tiny"]["trials"] == 1 and len(list(csv.DictReader((out / "sweep.csv").open()))) == 1
