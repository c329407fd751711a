"""The sweep's progress bar: one line, the running tally, pure.

>>> print(progress_line(done=45, total=200, ok=40, failed=1, retried=2, before=4,
...                     elapsed_s=90.0, width=20))
[####----------------]  45/200  ok 40  failed 1  retried 2  (4 from before)  0.46/s  eta 5m40s
>>> print(progress_line(done=3, total=3, ok=3, failed=0, retried=0, before=0,
...                     elapsed_s=5.0, width=10))
[##########] 3/3  ok 3  failed 0  0.60/s  eta 0s
"""

from __future__ import annotations

__all__ = ["progress_line"]


def progress_line(
    *,
    done: int,
    total: int,
    ok: int,
    failed: int,
    retried: int,
    before: int,
    elapsed_s: float,
    width: int = 30,
) -> str:
    """``[###---] done/total``, the tally, this run's rate [tasks/s] and the time left."""
    filled = 0 if total == 0 else round(width * done / total)
    bar = "#" * filled + "-" * (width - filled)
    digits = len(str(total))
    line = f"[{bar}] {done:>{digits}}/{total}  ok {ok}  failed {failed}"
    if retried:
        line += f"  retried {retried}"
    if before:
        line += f"  ({before} from before)"
    ran = done - before
    if ran > 0 and elapsed_s > 0:
        rate = ran / elapsed_s
        line += f"  {rate:.2f}/s  eta {_duration((total - done) / rate)}"
    return line


def _duration(seconds: float) -> str:
    """``1h02m``, ``5m38s``, ``12s``."""
    s = round(seconds)
    if s >= 3600:
        return f"{s // 3600}h{s % 3600 // 60:02d}m"
    if s >= 60:
        return f"{s // 60}m{s % 60:02d}s"
    return f"{s}s"
