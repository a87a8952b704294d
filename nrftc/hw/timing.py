"""Pacing at the wall clock and the loop's timing statistics.

:class:`Pacer` keeps absolute deadlines on ``time.monotonic_ns`` (deadline k = start + k period, never
"now + period", so errors do not accumulate): it sleeps until ``spin`` before the deadline, then spins, as
ur_rtde's ``waitPeriod`` does. After an overrun it skips the deadlines already past (ros2_control's policy)
rather than running late cycles back to back.

:class:`CycleStats` records per cycle the law's compute time, the period error and the overrun into
preallocated arrays (no allocation per cycle) and sums them up after the run (:meth:`CycleStats.summary`).
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Iterator
from typing import Any

import numpy as np

_now = time.monotonic_ns

#: default spin window before a deadline [s]: sleep until then, then busy-wait
DEFAULT_SPIN = 200e-6


class Pacer:
    """Absolute-deadline pacing: ``wait()`` returns at ``start + k period`` for k = 1, 2, ...

    Args:
        period: the period [s] > 0.
        spin: how long before a deadline the sleep ends and the busy-wait starts [s] (0: sleep only).

    Attributes:
        period_ns: the period [ns]; deadline_ns: the next deadline [ns] (``time.monotonic_ns`` clock).
        skipped: deadlines skipped because the caller came back after them (cycles lost to overruns).
    """

    def __init__(self, period: float, spin: float = DEFAULT_SPIN):
        if not (period > 0):
            raise ValueError(f"period = {period!r}: expected a number > 0 [s]")
        self.period_ns = round(period * 1e9)
        self.spin_ns = max(0, round(spin * 1e9))
        self.deadline_ns = 0
        self.skipped = 0

    def start(self, now_ns: int | None = None) -> int:
        """Set the first deadline one period after ``now_ns`` (default: now); return that deadline [ns]."""
        self.deadline_ns = (_now() if now_ns is None else now_ns) + self.period_ns
        self.skipped = 0
        return self.deadline_ns

    def wait(self) -> int:
        """Sleep, then spin, until the current deadline; move it one period on; return the time of return [ns].

        A caller already past the deadline returns at once; deadlines more than a period past are skipped
        (counted in :attr:`skipped`) so the next one lies in the future.
        """
        deadline = self.deadline_ns
        now = _now()
        rest = deadline - now - self.spin_ns
        if rest > 0:
            time.sleep(rest * 1e-9)
        while _now() < deadline:
            pass
        now = _now()
        nxt = deadline + self.period_ns
        if now >= nxt:  # an overrun of more than a period: skip the deadlines already past
            missed = (now - deadline) // self.period_ns
            self.skipped += missed
            nxt += missed * self.period_ns
        self.deadline_ns = nxt
        return now


class CycleStats:
    """Per-cycle timing of a control loop, in preallocated arrays (N cycles at most).

    Args:
        capacity: the most cycles recorded (later cycles are counted, not stored).
        period: the nominal period [s].

    Attributes:
        n: cycles recorded; compute_ns, period_err_ns, overrun_ns: (capacity,) int64 arrays [ns].
        missed: missed deadlines (cycles whose command was written after their deadline, plus samples lost);
        run, longest_run: the current and the longest run of consecutive misses.
    """

    def __init__(self, capacity: int, period: float):
        self.capacity = int(capacity)
        self.period_ns = round(period * 1e9)
        self.compute_ns = np.zeros(self.capacity, dtype=np.int64)
        self.period_err_ns = np.zeros(self.capacity, dtype=np.int64)
        self.overrun_ns = np.zeros(self.capacity, dtype=np.int64)
        self.n = 0
        self.missed = 0
        self.lost = 0
        self.run = 0
        self.longest_run = 0
        self._last_start = 0

    def record(self, start_ns: int, compute_ns: int, end_ns: int, deadline_ns: int, lost: int = 0) -> int:
        """Record one cycle; return the run of consecutive misses up to it (the lost samples before it included).

        Args:
            start_ns: when the cycle began (its state arrived, or the pacer woke) [ns].
            compute_ns: the law's compute time [ns].
            end_ns: when the command was written [ns]; deadline_ns: when it was due [ns].
            lost: samples lost before this one (a gap in the sequence numbers): each counts as a miss.
        """
        k = self.n
        over = end_ns - deadline_ns
        if k < self.capacity:
            self.compute_ns[k] = compute_ns
            self.period_err_ns[k] = 0 if k == 0 else start_ns - self._last_start - self.period_ns
            self.overrun_ns[k] = over if over > 0 else 0
        self._last_start = start_ns
        self.n = k + 1
        if over <= 0 and not lost:
            self.run = 0
            return 0
        run = self.run
        if lost:
            self.lost += lost
            self.missed += lost
            run += lost
        if over > 0:
            self.missed += 1
            run += 1
        if run > self.longest_run:
            self.longest_run = run
        self.run = run if over > 0 else 0  # an on-time cycle ends the run (after the lost samples before it)
        return run

    def lose(self, lost: int) -> int:
        """Count ``lost`` samples (a gap in the sequence numbers) before a cycle that does not run (the loop stops at
        the gap): each is a miss; return the run of consecutive misses with them."""
        self.lost += lost
        self.missed += lost
        self.run += lost
        self.longest_run = max(self.longest_run, self.run)
        return self.run

    def summary(self) -> dict[str, Any]:
        """The run's statistics (JSON-ready).

        Cycles run, ticks (cycles + samples lost), missed deadlines (count, share [-], longest run), lost
        samples, and for the compute time, the absolute period error and the overrun their ``p50``, ``p99``,
        ``p99.9`` and ``max`` [us]."""
        n = min(self.n, self.capacity)
        out: dict[str, Any] = {
            "cycles": int(self.n),
            "ticks": int(self.n + self.lost),
            "period_us": self.period_ns / 1e3,
            "missed_deadlines": int(self.missed),
            "missed_fraction": float(self.missed / max(self.n + self.lost, 1)),
            "longest_miss_run": int(self.longest_run),
            "lost_samples": int(self.lost),
        }
        for key, arr in (
            ("compute_us", self.compute_ns[:n]),
            ("period_error_us", np.abs(self.period_err_ns[1:n])),
            ("overrun_us", self.overrun_ns[:n]),
        ):
            out[key] = percentiles(arr / 1e3)
        return out


def set_realtime(priority: int = 50) -> str:
    """Ask for SCHED_FIFO at ``priority`` for this process (Linux; needs CAP_SYS_NICE); return what happened.

    The kernel's RT throttling (``sched_rt_runtime_us``, 95 % by default) keeps a runaway loop from taking a
    core entirely.
    """
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (AttributeError, OSError) as err:
        return f"--realtime: SCHED_FIFO refused ({err}); running at normal priority"
    return f"--realtime: SCHED_FIFO priority {priority}"


@contextlib.contextmanager
def realtime(on: bool, priority: int = 50) -> Iterator[str]:
    """SCHED_FIFO inside the block when ``on`` (then the previous policy again); yields what happened ("" off)."""
    if not on:
        yield ""
        return
    try:
        before = os.sched_getscheduler(0), os.sched_getparam(0)
    except (AttributeError, OSError):
        before = None
    what = set_realtime(priority)
    try:
        yield what
    finally:
        if before is not None:
            with contextlib.suppress(OSError):
                os.sched_setscheduler(0, before[0], before[1])


def percentiles(values: np.ndarray) -> dict[str, float]:
    """``{"p50", "p99", "p99.9", "max"}`` of values (N,) (all 0.0 for an empty array), in their unit."""
    if len(values) == 0:
        return {"p50": 0.0, "p99": 0.0, "p99.9": 0.0, "max": 0.0}
    p = np.percentile(values, [50.0, 99.0, 99.9])
    return {"p50": float(p[0]), "p99": float(p[1]), "p99.9": float(p[2]), "max": float(np.max(values))}


__all__ = ["DEFAULT_SPIN", "CycleStats", "Pacer", "percentiles", "realtime", "set_realtime"]
