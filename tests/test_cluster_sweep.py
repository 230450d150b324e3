"""`rownav sweep --address ...` on an existing Ray cluster (a head started on this machine).

Both forms of the address: the head's GCS (``HOST:PORT``, the sweep joins as a driver) and Ray's
client (``ray://HOST:PORT``). The head, and every Ray the tests start, is one node on 127.0.0.1
(``LOCAL_RAY_ENV``, set in conftest), and the test checks that the head listens on loopback only.
The client form runs only with ``ROWNAV_RAY_CLIENT_TEST=1``: on this 2-core machine under load,
Ray's client server failed to start its per-client server within 120 s in 4 of 9 runs with the
head on the machine's address and 2 of 10 with it on loopback (Ray's "Initialization failure from
server", that server's log empty), which would fail CI for a cause inside Ray.
"""

from __future__ import annotations

import json
import os

import pytest

CLIENT_SKIP = pytest.mark.skipif(
    os.environ.get("ROWNAV_RAY_CLIENT_TEST") != "1",
    reason="Ray's client server does not always start its per-client server on a loaded 2-core machine; ROWNAV_RAY_CLIENT_TEST=1 runs it",
)


@pytest.mark.parametrize("form", ["gcs", pytest.param("client", marks=CLIENT_SKIP)])
def test_a_sweep_runs_on_a_ray_cluster_given_its_address(form):
    """``--address``: the same trials on an existing cluster (a head in a temporary directory of
    its own, so no ``/tmp/ray`` cluster file is left for later runs)."""
    pytest.importorskip("ray", reason="the sweep runs on Ray (pip install 'ray>=2.40')")
    if form == "client":
        pytest.importorskip("grpc", reason="--address ray:// needs ray[client]")
    import shutil
    import signal
    import subprocess
    import sys
    import tempfile
    import time
    from pathlib import Path

    from harness.serve import free_port

    root = Path(__file__).resolve().parent.parent
    temp = Path(tempfile.mkdtemp(prefix="rayh", dir="/tmp"))  # short: Ray's socket paths live under it
    client_port, gcs_port = free_port(), free_port()
    # a loaded 2-core machine may need more than Ray's 30 s to start the per-client server
    env = dict(os.environ, RAY_USAGE_STATS_ENABLED="0", RAY_CLIENT_SERVER_CHECK_CHANNEL_TIMEOUT_S="120")
    ray_cli = [sys.executable, "-c", "import sys; from ray.scripts.scripts import main; sys.exit(main())"]
    # a cluster with token authentication (Ray's default for `ray start` since 2.5x): the head and
    # the sweep share a token made for this test (HOME here: not the user's own ~/.ray)
    made = subprocess.run([*ray_cli, "get-auth-token", "--generate"], env=dict(env, HOME=str(temp)), capture_output=True, timeout=60)
    if made.returncode == 0 and (temp / ".ray" / "auth_token").exists():
        env["RAY_AUTH_TOKEN_PATH"] = str(temp / ".ray" / "auth_token")
    head_out = (temp / "head.out").open("w")
    head = subprocess.Popen(
        [*ray_cli, "start", "--head", "--block", "--node-ip-address", "127.0.0.1", "--port", str(gcs_port), "--temp-dir", str(temp),
         "--ray-client-server-port", str(client_port), "--num-cpus", "1", "--include-dashboard", "false", "--disable-usage-stats"],
        env=env, cwd=temp, start_new_session=True, stdout=head_out, stderr=subprocess.STDOUT,
    )  # fmt: skip

    def head_logs() -> str:
        logs = sorted(temp.glob("session_*/logs/ray_client_server*"))
        return "\n".join(f"--- {p.name}\n{p.read_text(errors='replace')[-1500:]}" for p in logs)

    try:
        t0 = time.monotonic()
        while "Ray runtime started" not in (temp / "head.out").read_text(errors="replace"):  # the head's own word that it is up
            assert head.poll() is None and time.monotonic() - t0 < 120, "the Ray head did not start"
            time.sleep(0.5)
        import psutil

        from tests.helpers.built import loopback

        listening = set()
        for p in [psutil.Process(head.pid), *psutil.Process(head.pid).children(recursive=True)]:
            try:  # a short-lived helper may be gone by now
                listening |= {(p.name(), c.laddr.ip) for c in p.net_connections(kind="inet") if c.status == psutil.CONN_LISTEN}
            except psutil.Error:
                continue
        assert listening and all(loopback(ip) for _, ip in listening), listening  # the head is on 127.0.0.1 alone
        address = f"ray://127.0.0.1:{client_port}" if form == "client" else f"127.0.0.1:{gcs_port}"
        out = temp / "sweep"
        argv = ["sweep", "--fields", "tiny", "--seeds", "0", "--corners", "S1", "--address", address]
        r = subprocess.run(
            [sys.executable, "-m", "navigator.cli", *argv, "--out", str(out), "--quiet"],
            cwd=root, env=env, capture_output=True, text=True, timeout=400,
        )  # fmt: skip
        assert r.returncode == 0, r.stderr[-2000:] + head_logs()
        doc = json.loads((out / "sweep.json").read_text())
        assert doc["ran"] == 1 and doc["fields"]["tiny"]["coverage_mean_pct"] == 100.0
        assert (out / "trials" / "tiny-s0-S1" / "trial.json").exists()
    finally:
        os.killpg(head.pid, signal.SIGTERM)
        try:
            head.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(head.pid, signal.SIGKILL)
        head_out.close()
        shutil.rmtree(temp, ignore_errors=True)
