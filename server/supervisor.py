"""The supervisor of the navigator process: starts it, forwards commands, keeps the latest
state and camera frame for every viewer, and watches the heartbeat.

If the navigator process exits or sends nothing for ``heartbeat_timeout`` seconds, the
supervisor reports ``fault`` with the cause, kills a hung process, and shows the robot
stopped. A ``start`` after that starts a fresh navigator process.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import multiprocessing as mp
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from navigator.core.messages import Command, CommandResult, EStop, Mode, NavigatorState, Start, Teleop
from navigator.runtime.navigator import NavigatorConfig
from server.channel import command_msg, read_result, read_state
from server.lease import ManualLease, TeleopDeadman
from server.navproc import NavProcConfig, navigator_main
from server.runs import RunStore


@dataclass
class Snapshot:
    """What the supervisor knows now (read by the API and the streams)."""

    state: NavigatorState | None = None
    jpeg: bytes | None = None
    fps: float = 0.0
    recording: str | None = None
    sent: float = 0.0  # navigator's wall time when it sent the state
    received: float = 0.0
    seq: int = 0
    frame_seq: int = 0
    hello: dict | None = None
    fault: str | None = None
    last_run: dict | None = None
    runs_ended: int = 0
    history: list[tuple[float, float, float]] = field(default_factory=list)  # (t, x, y) of the current run

    def track(self, state: NavigatorState) -> None:
        """The run's track, a point every 2 cm (thinned to half past 20000 points)."""
        p = state.pose_true or state.pose
        if state.mode in (Mode.AUTO, Mode.PAUSED, Mode.MANUAL):
            if not self.history or abs(self.history[-1][1] - p.x) + abs(self.history[-1][2] - p.y) > 0.02:
                self.history.append((state.t, p.x, p.y))
                if len(self.history) > 20000:
                    self.history = self.history[::2]


class Supervisor:
    def __init__(
        self,
        config: NavProcConfig,
        target: Callable = navigator_main,
        heartbeat_timeout: float = 1.0,
        startup_timeout: float = 60.0,
        safety=None,
    ) -> None:
        self.config = config
        self.target = target
        self.heartbeat_timeout = heartbeat_timeout
        self.startup_timeout = startup_timeout
        self.snap = Snapshot()
        self.proc: mp.process.BaseProcess | None = None
        self._conn = None
        self._send_lock = threading.Lock()
        self._ids = 0
        self._pending: dict[int, asyncio.Future] = {}
        self._loop: asyncio.AbstractEventLoop | None = None
        self._changed: asyncio.Condition | None = None
        self._reader: threading.Thread | None = None
        self._watchdog: asyncio.Task | None = None
        self._started_at = 0.0
        self.listeners: list[Callable[[Snapshot], None]] = []
        self.safety = safety  # server.safety.ZeroVelocity for a robot on the wire, else None
        self.deadman = TeleopDeadman()
        self.crash_writer: threading.Thread | None = None  # ends the run of a navigator that died
        self.lease = ManualLease()  # who holds manual control (server/lease.py)

    # -- lifecycle -------------------------------------------------------------------------------
    async def start(self) -> None:
        self._loop = asyncio.get_running_loop()
        self._changed = asyncio.Condition()
        await self.spawn()
        self._watchdog = asyncio.create_task(self._watch())

    async def spawn(self) -> None:
        """A fresh navigator process (the old one, if any, is killed first)."""
        self._kill()
        ctx = mp.get_context("spawn")
        parent, child = ctx.Pipe(duplex=True)
        self.proc = ctx.Process(target=self.target, args=(child, self.config), daemon=True, name="rownav-navigator")
        self.proc.start()
        child.close()
        self._conn = parent
        self._started_at = time.monotonic()
        self.snap.fault = None
        self.snap.hello = None
        self.snap.history = []
        self._reader = threading.Thread(target=self._read, args=(parent, self.proc), daemon=True, name="rownav-channel")
        self._reader.start()

    def zero_velocity(self, why: str, wait: bool = False) -> None:
        """A robot on the wire hears zero velocity from the supervisor itself."""
        if self.safety is not None:
            self.safety.stop(why, wait=wait)

    async def stop(self) -> None:
        self.zero_velocity("supervisor shutting down", wait=True)  # every repeat out before the process ends
        if self._watchdog is not None:
            self._watchdog.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._watchdog
        if self.proc is not None and self.proc.is_alive() and self._conn is not None:
            with contextlib.suppress(Exception):
                with self._send_lock:
                    self._conn.send({"kind": "shutdown"})
            self.proc.join(timeout=3.0)
        self._kill()

    def _kill(self) -> None:
        p = self.proc
        if p is not None and p.is_alive():
            p.kill()
            p.join(timeout=2.0)
        if self._conn is not None:
            with contextlib.suppress(Exception):
                self._conn.close()
        self._conn = None
        for fut in self._pending.values():
            if not fut.done():
                fut.set_result(None)
        self._pending.clear()

    @property
    def alive(self) -> bool:
        return self.proc is not None and self.proc.is_alive() and self.snap.fault is None

    @property
    def pid(self) -> int | None:
        return self.proc.pid if self.proc is not None else None

    # -- the channel --------------------------------------------------------------------------------
    def _read(self, conn, proc) -> None:
        """Reader thread: messages in, handed to the event loop."""
        while True:
            try:
                msg = conn.recv()
            except (EOFError, OSError):
                return
            except Exception:
                continue
            if self._loop is None or self.proc is not proc:
                return
            self._loop.call_soon_threadsafe(self._on_message, msg, proc)

    def _on_message(self, msg: dict, proc) -> None:
        if proc is not self.proc or self.snap.fault is not None:
            return  # a message from a process already given up on
        kind = msg.get("kind")
        s = self.snap
        if kind == "state":
            state = read_state(msg)
            s.state, s.sent, s.fps, s.recording = state, float(msg["sent"]), float(msg["fps"]), msg.get("recording")
            s.received = time.time()
            s.seq += 1
            if msg.get("jpeg"):
                s.jpeg = msg["jpeg"]
                s.frame_seq += 1
            s.track(state)
            self._notify()
        elif kind == "result":
            fut = self._pending.pop(int(msg["id"]), None)
            if fut is not None and not fut.done():
                fut.set_result(read_result(msg))
        elif kind == "hello":
            s.hello = msg
            s.received = time.time()
        elif kind == "run":
            s.last_run = json.loads(msg["run"])
            s.runs_ended += 1
            self._notify()

    def _notify(self) -> None:
        for fn in self.listeners:
            with contextlib.suppress(Exception):
                fn(self.snap)
        if self._changed is not None:
            cond = self._changed

            async def wake() -> None:
                async with cond:
                    cond.notify_all()

            asyncio.ensure_future(wake())

    async def wait_change(self, seq: int, timeout: float = 1.0) -> int:
        """Wait until a state newer than ``seq`` arrives (or the timeout); returns the latest seq."""
        assert self._changed is not None
        if self.snap.seq != seq:
            return self.snap.seq
        with contextlib.suppress(asyncio.TimeoutError):
            async with self._changed:
                await asyncio.wait_for(self._changed.wait_for(lambda: self.snap.seq != seq), timeout)
        return self.snap.seq

    async def _watch(self) -> None:
        while True:
            await asyncio.sleep(0.05)
            p = self.proc
            if p is None or self.snap.fault is not None:
                continue
            now = time.time()
            self.check_deadman()
            if not p.is_alive():
                self._fault(f"navigator process exited (exit code {p.exitcode})")
            elif self.snap.hello is None:
                if time.monotonic() - self._started_at > self.startup_timeout:
                    self._fault(f"navigator process did not start within {self.startup_timeout:.0f} s: killed")
            elif now - max(self.snap.received, 0.0) > self.heartbeat_timeout:
                self._fault(f"navigator not answering for {self.heartbeat_timeout:.1f} s: killed")

    def _end_run(self, store, run_id: str, cause: str) -> None:
        meta = store.end_crashed(run_id, "fault", cause)
        if meta is not None and self._loop is not None:
            self._loop.call_soon_threadsafe(self._run_ended, meta)

    def _run_ended(self, meta: dict) -> None:
        self.snap.last_run = meta
        self.snap.runs_ended += 1
        self._notify()

    def check_deadman(self) -> None:
        """Zero velocity once manual control has had no teleop for the navigator's teleop time."""
        st = self.snap.state
        timeout = (self.snap.hello or {}).get("teleop_timeout_s", NavigatorConfig().teleop_timeout)  # the navigator's own
        if self.deadman.fires(time.monotonic(), st is not None and st.mode is Mode.MANUAL, timeout):
            self.zero_velocity("teleop dead-man")

    def _fault(self, cause: str) -> None:
        """The navigator is gone: report it, show the robot stopped, and end its run now with
        the real cause (its recording re-finalised on a thread)."""
        self.zero_velocity(cause)
        self.snap.fault = cause
        run_id, self.snap.recording = self.snap.recording, None
        if run_id:
            store = RunStore(Path(self.config.data))
            self.crash_writer = threading.Thread(target=self._end_run, args=(store, run_id, cause), daemon=True, name="rownav-end-run")
            self.crash_writer.start()
        st = self.snap.state
        if st is not None:
            self.snap.state = st.model_copy(
                update={"mode": Mode.FAULT, "cause": cause, "event": cause, "cmd": st.cmd.model_copy(update={"v": 0.0, "w": 0.0})}
            )
            self.snap.seq += 1
        self.snap.fps = 0.0
        self._kill()
        self._notify()

    # -- commands ---------------------------------------------------------------------------------
    async def command(self, cmd: Command, timeout: float = 3.0) -> CommandResult:
        mode = self.snap.state.mode if self.snap.state else Mode.IDLE
        if isinstance(cmd, EStop):
            self.zero_velocity(f"emergency stop by {cmd.source}")  # before the child hears of it
        elif isinstance(cmd, Teleop):
            self.deadman.teleop(time.monotonic())
        if isinstance(cmd, Start) and not self.alive:
            await self.spawn()
            t0 = time.monotonic()
            while self.snap.hello is None and time.monotonic() - t0 < self.startup_timeout:
                if self.snap.fault is not None:
                    return CommandResult(accepted=False, mode=Mode.FAULT, message=self.snap.fault)
                await asyncio.sleep(0.05)
        if not self.alive or self._conn is None:
            return CommandResult(
                accepted=False, mode=Mode.FAULT if self.snap.fault else mode, message=self.snap.fault or "navigator not running"
            )
        assert self._loop is not None
        self._ids += 1
        fut = self._loop.create_future()
        self._pending[self._ids] = fut
        try:
            with self._send_lock:
                self._conn.send(command_msg(self._ids, cmd))
        except (OSError, BrokenPipeError) as exc:
            self._pending.pop(self._ids, None)
            return CommandResult(accepted=False, mode=mode, message=f"navigator unreachable: {exc}")
        if isinstance(cmd, Start):  # a start may wait for a robot's sensors (its discovery grace)
            timeout += float((self.snap.hello or {}).get("start_grace_s", 0.0))
        try:
            res = await asyncio.wait_for(fut, timeout)
        except asyncio.TimeoutError:
            self._pending.pop(self._ids, None)
            return CommandResult(accepted=False, mode=mode, message="navigator did not answer")
        if res is None:
            return CommandResult(accepted=False, mode=Mode.FAULT, message=self.snap.fault or "navigator stopped")
        return res
