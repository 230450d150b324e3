"""``rownav serve`` for tests and benchmarks: a real uvicorn server in a child process, on loopback."""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parent.parent


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def stop_group(proc: subprocess.Popen) -> None:
    """SIGTERM to a child's process group, SIGKILL after 10 s."""
    with contextlib.suppress(ProcessLookupError):
        os.killpg(proc.pid, signal.SIGTERM)
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=5)


def wait_for(fn, timeout: float = 10.0, interval: float = 0.05):
    """Poll ``fn`` until it returns something truthy (or raise after ``timeout`` seconds)."""
    t0 = time.monotonic()
    last = None
    while time.monotonic() - t0 < timeout:
        try:
            last = fn()
        except (httpx.HTTPError, KeyError, TypeError):
            last = None
        if last:
            return last
        time.sleep(interval)
    raise AssertionError(f"condition not met within {timeout} s (last: {last!r})")


class Server:
    def __init__(
        self,
        data: Path,
        token: str = "test-token",
        field: str = "tiny",
        viser: bool = False,
        rerun: bool = False,
        extra: list[str] | None = None,
    ) -> None:
        self.port = free_port()
        self.token = token
        self.data = data
        self.url = f"http://127.0.0.1:{self.port}"
        args = [sys.executable, "-m", "navigator.cli", "serve", "--field", field, "--port", str(self.port)]
        args += ["--token", token, "--data", str(data)]
        if viser:
            self.viser_port = free_port()
            args += ["--viser-port", str(self.viser_port)]
        else:
            args += ["--no-viser"]
        if rerun:
            args += ["--rerun-port", str(free_port()), "--rerun-grpc-port", str(free_port())]
        else:
            args += ["--no-rerun"]
        args += extra or []
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        self.log = open(data.parent / f"server-{self.port}.log", "w")  # noqa: SIM115
        self.proc = subprocess.Popen(args, cwd=ROOT, stdout=self.log, stderr=subprocess.STDOUT, env=env, start_new_session=True)
        self.client = httpx.Client(base_url=self.url, timeout=5.0)
        wait_for(lambda: self.client.get("/api/field").status_code in (200, 404), timeout=90)  # 404: a robot without a map
        wait_for(lambda: self.client.get("/api/state").json()["seq"] > 0, timeout=30)

    def auth(self, operator: str = "tester") -> dict:
        return {"Authorization": f"Bearer {self.token}", "X-Operator": operator}

    def post(self, path: str, json=None, operator: str = "tester", headers=None) -> httpx.Response:
        return self.client.post(path, json=json, headers=headers if headers is not None else self.auth(operator))

    def state(self) -> dict:
        return self.client.get("/api/state").json()

    def close(self) -> None:
        self.client.close()
        stop_group(self.proc)
        self.log.close()
