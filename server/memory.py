"""Handing freed heap back to the system. glibc keeps what a burst of clients freed (their
buffers, their JSON) in the process's arenas, so the RSS stays at its peak long after they
left; ``malloc_trim`` returns the free pages. A no-op where the C library has no such call."""

from __future__ import annotations

import asyncio
import contextlib
import ctypes
import ctypes.util

TRIM_EVERY_S = 5.0


def _malloc_trim():
    with contextlib.suppress(OSError, AttributeError, TypeError):
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        fn = libc.malloc_trim
        fn.argtypes, fn.restype = [ctypes.c_size_t], ctypes.c_int
        return fn
    return None


_TRIM = _malloc_trim()


def trim() -> bool:
    """Return the heap's free pages to the system; True where that was possible here."""
    if _TRIM is None:
        return False
    _TRIM(0)
    return True


async def trim_forever(every_s: float = TRIM_EVERY_S) -> None:
    """Trim now and then (a few ms each, off nothing the navigator waits on)."""
    while True:
        await asyncio.sleep(every_s)
        trim()
