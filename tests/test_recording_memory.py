"""A run's file recording must not grow the navigator: rerun kept its footer's chunk index in
the writer's memory (~700 B a chunk, ~100 chunks a second of a run: the navigator grew
~7 MB/min). The recorder now writes without a footer and adds it when it closes."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from navigator.presentation.record import rerun_cli

CHUNKS = 20000

SCRIPT = """
import json, sys
import rerun as rr
from navigator.presentation.record import RerunRecorder

def rss_mb():
    for line in open("/proc/self/status"):
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024

rec = RerunRecorder(sys.argv[1], recording_id="memory-test")
stream = rec.rec
for i in range(200):  # warm-up: rerun's own buffers and threads
    stream.set_time("step", sequence=i); stream.log("x", rr.Scalars(float(i))); stream.flush()
before = rss_mb()
for i in range(200, 200 + int(sys.argv[2])):
    stream.set_time("step", sequence=i); stream.log("x", rr.Scalars(float(i))); stream.flush()  # one chunk each
after = rss_mb()
final = rec.close()
print(json.dumps({"grew_mb": after - before, "final": bool(final)}))
"""


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="reads the RSS from /proc (Linux)")
def test_a_file_recording_keeps_the_writer_flat_and_closes_with_a_footer(tmp_path):
    rrd = tmp_path / "run.rrd"
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT, str(rrd), str(CHUNKS)], capture_output=True, text=True, timeout=300, cwd=Path(__file__).parent.parent
    )
    assert out.returncode == 0, out.stderr[-2000:]
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["grew_mb"] < 4.0, result  # was ~14 MB for 20 000 chunks
    assert "write_footer" not in out.stderr  # rerun's warning about the missing footer is ours to handle, not the operator's
    cli = rerun_cli()
    if cli is None:
        pytest.skip("the rerun command is not installed: the footer cannot be written")
    assert result["final"]
    verify = subprocess.run([cli, "rrd", "verify", str(rrd)], capture_output=True, text=True, timeout=120)
    assert verify.returncode == 0, verify.stderr[-1000:]
    stats = subprocess.run([cli, "rrd", "print", str(rrd)], capture_output=True, text=True, timeout=120)
    assert stats.returncode == 0 and stats.stdout.count("Chunk") >= 1


def test_a_run_cut_off_before_its_footer_is_mended_at_the_next_start(tmp_path):
    """A run ended (its outcome written) but shut down before its recording got its footer:
    the next start gives it one, keeping its data."""
    import rerun as rr

    from server.runs import RunStore

    cli = rerun_cli()
    if cli is None:
        pytest.skip("the rerun command is not installed: the footer cannot be written")
    store = RunStore(tmp_path)
    store.write_meta("20261216-000000", {"id": "20261216-000000", "outcome": "stopped"})
    rrd = tmp_path / "20261216-000000" / "run.rrd"
    stream = rr.RecordingStream("rownav", recording_id="cut-off")
    stream.save(str(rrd), write_footer=False)
    for i in range(50):
        stream.set_time("step", sequence=i)
        stream.log("x", rr.Scalars(float(i)))
    stream.flush()
    stream.disconnect()
    assert subprocess.run([cli, "rrd", "verify", str(rrd)], capture_output=True).returncode != 0
    assert store.mark_interrupted() == 0  # it was not running: its outcome stays
    meta = store.read_meta(rrd.parent / "run.json")
    assert meta["outcome"] == "stopped" and meta["recording_repaired"] is True
    assert subprocess.run([cli, "rrd", "verify", str(rrd)], capture_output=True).returncode == 0
