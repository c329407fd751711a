"""A wall-time limit on the code a thread runs: :class:`TaskTimeout` raised in it.

A sweep's offline flight is a pure-Python loop in a Dask worker's thread,
where no signal can reach it (``signal.alarm`` is the main thread's). A
watchdog thread raises the timeout in the flight's own thread instead
(``PyThreadState_SetAsyncExc``); Python delivers it at the flight's next
bytecode, so a flight inside one long C call stops when that returns.

>>> import time
>>> try:
...     with deadline(0.05):
...         while True:
...             time.sleep(0.001)
... except TaskTimeout as exc:
...     print(exc)
took longer than 0.05 s
>>> with deadline(5.0):
...     x = 1 + 1
"""

from __future__ import annotations

import contextlib
import ctypes
import threading
from collections.abc import Iterator

__all__ = ["TaskTimeout", "deadline"]


_AGAIN_S = 0.05


class TaskTimeout(Exception):
    """A task ran past its ``timeout_s``."""


@contextlib.contextmanager
def deadline(timeout_s: float) -> Iterator[None]:
    """Run the body for at most ``timeout_s`` of wall time, else raise :class:`TaskTimeout`."""
    target = threading.get_ident()
    lock = threading.Lock()
    finished = threading.Event()

    def watch() -> None:
        wait_s = timeout_s
        while not finished.wait(wait_s):
            with lock:
                if not finished.is_set():
                    ctypes.pythonapi.PyThreadState_SetAsyncExc(
                        ctypes.c_ulong(target), ctypes.py_object(_Expired)
                    )
            wait_s = _AGAIN_S  # raised inside a GC callback or a __del__ it is ignored: again

    watchdog = threading.Thread(target=watch, name="sweep-deadline", daemon=True)
    watchdog.start()
    try:
        try:
            yield
        finally:
            with lock:  # after this the watchdog cannot fire; one that fired is raised by now
                finished.set()
    except _Expired:
        raise TaskTimeout(f"took longer than {timeout_s:g} s") from None
    finally:
        watchdog.join()


class _Expired(BaseException):
    """Raised into the thread by the watchdog; BaseException, so no ``except Exception``
    in the flight swallows it."""
