"""What a node's ``/diagnostics`` says once a second, from the cycles of that second (rclpy-free).

Every cycle hands its outcome to ``Health.cycle``; ``Health.report`` then condenses the period
into one status: the level is the worst of

* ERROR: a cycle raised (its error is in the node's log), or no skeleton sample arrived for
  ``NO_INPUT_S`` (none at all since start-up included);
* WARN: the newest sample is older than ``STALE_INPUT_S`` on the node's clock (a bag replayed on
  wall time without ``/clock``, a stalled driver), a problem the node adds (no goal source,
  solves cut by the time budget), or a cycle that warned;
* OK otherwise;

and the message names every problem, then the latest cycle's own message. Values carry the
counters, the rate, the latency and input age, what the cycles of the period were conditioned
on, the per-cycle series of the period (for benchmarks), and the latest cycle's own values.
"""

from __future__ import annotations

import ctypes
import os
import re
import threading
from dataclasses import dataclass, field

import numpy as np

OK, WARN, ERROR = 0, 1, 2
#: A newest skeleton sample older than this (s, on the node's clock) is stale.
STALE_INPUT_S = 0.5
#: No skeleton sample arriving for this long (s, wall time) is no input.
NO_INPUT_S = 1.0


@dataclass
class _Cycle:
    level: int
    message: str
    values: dict
    latency_ms: float
    input_age_s: float | None
    series: dict = field(default_factory=dict)


def outcome(message: str) -> str:
    """A cycle message without its numbers, for counting outcomes ("goal contact expected in
    N s, outside the horizon", "conditioned on the grasp goal at step N")."""
    return re.sub(r"-?\d+(\.\d+)?", "N", message.split(":")[0])


class Health:
    """The cycles of one reporting period, and the status they add up to."""

    def __init__(self):
        self._cycles: list[_Cycle] = []
        self._last: _Cycle | None = None
        self._errors_reported = 0
        self._notes: dict[str, int] = {}

    def note(self, level: int, message: str) -> None:
        """A state of the node that is not a cycle ("waiting for 1 s of skeleton data"), said
        in the next status."""
        self._notes[message] = max(level, self._notes.get(message, level))

    def cycle(self, level: int, message: str, values: dict | None = None, latency_ms: float = 0.0,
              input_age_s: float | None = None, series: dict | None = None) -> None:
        """One cycle's outcome; ``series`` holds per-cycle numbers reported as lists."""
        c = _Cycle(level, message, dict(values or {}), latency_ms, input_age_s, dict(series or {}))
        self._cycles.append(c)
        self._last = c

    def report(self, period_s: float, *, newest_input_s: float | None, now_s: float,
               since_input_s: float | None, errors_total: int, problems: list[tuple[int, str]] = (),
               counters: dict | None = None, topic: str = "/mocap/skeleton") -> tuple[int, str, dict]:
        """The status of the period that ends now, as (level, message, values); starts the next.

        ``newest_input_s``: stamp of the newest skeleton sample (None: none yet); ``now_s``: the
        node's clock; ``since_input_s``: wall seconds since a sample last arrived (None: never);
        ``errors_total``: cycles that raised since start-up."""
        cycles, self._cycles = self._cycles, []
        found: list[tuple[int, str]] = []
        if since_input_s is None:
            found.append((ERROR, f"no input: waiting for skeleton data on {topic}"))
        elif since_input_s > NO_INPUT_S:
            found.append((ERROR, f"no input: no skeleton sample on {topic} for {since_input_s:.1f} s"))
        new_errors = errors_total - self._errors_reported
        self._errors_reported = errors_total
        if new_errors > 0:
            found.append((ERROR, f"{new_errors} cycle{'s' if new_errors > 1 else ''} failed in the last "
                                 f"{period_s:.0f} s (the error is in the node's log)"))
        age = None if newest_input_s is None else now_s - newest_input_s
        if age is not None and age > STALE_INPUT_S and (since_input_s is None or since_input_s <= NO_INPUT_S):
            found.append((WARN, f"stale input: the newest skeleton sample is {age:.3g} s old on this node's clock "
                                "(replaying a bag? publish /clock, e.g. replay --clock, and run with "
                                "use_sim_time:=true)"))
        found += list(problems)
        found += [(lv, text) for text, lv in self._notes.items()]
        self._notes = {}
        worst_cycle = max((c.level for c in cycles), default=OK)
        level = max([worst_cycle] + [lv for lv, _ in found])
        last = self._last
        parts = [text for _, text in found]
        if last is not None and (cycles or not parts):
            parts.append(last.message if cycles else f"no cycle in the last {period_s:.0f} s; the last said: "
                                                      f"{last.message}")
        message = "; ".join(parts) if parts else "ready"
        latencies = [c.latency_ms for c in cycles]
        outcomes: dict[str, int] = {}
        for c in cycles:
            outcomes[outcome(c.message)] = outcomes.get(outcome(c.message), 0) + 1
        values = dict(counters or {})
        values.update({
            "cycles in the last period": len(cycles),
            "cycle rate Hz": round(len(cycles) / period_s, 2) if period_s > 0 else 0.0,
            "cycle latency ms": round(last.latency_ms, 2) if last is not None else 0.0,
            "cycle latency p50 ms": round(float(np.median(latencies)), 2) if latencies else 0.0,
            "cycle latency max ms": round(max(latencies), 2) if latencies else 0.0,
            "input age s": "none" if age is None else round(age, 3),
            "outcomes in the last period": "; ".join(f"{k}: {v}" for k, v in sorted(outcomes.items())) or "none",
            "cycle latencies ms (last period)": " ".join(f"{v:.2f}" for v in latencies),
            "input ages s (last period)": " ".join(f"{c.input_age_s:.4f}" for c in cycles
                                                  if c.input_age_s is not None),
        })
        names = sorted({k for c in cycles for k in c.series})
        for name in names:
            values[f"{name} (last period)"] = " ".join(f"{c.series[name]:.6g}" for c in cycles if name in c.series)
        if last is not None:
            for k, v in last.values.items():
                values.setdefault(k, v)
        return level, message, values


def parse_series(text: str) -> list[float]:
    """A series value ("1.0 2.5 ...") back into numbers (benchmarks, tests)."""
    return [float(v) for v in text.split()] if text else []


#: How often a process gives freed heap pages back to the system (s; ``release_free_heap``);
#: the environment variable ``AFFORDANCE_HEAP_TRIM_S`` sets another period, 0 turns it off.
HEAP_TRIM_PERIOD_S = 10.0
_heap = {"last": -np.inf, "libc": None}
_heap_lock = threading.Lock()


def release_free_heap(now_s: float, period_s: float | None = None) -> bool:
    """Hand the pages of freed heap memory back to the system (glibc's ``malloc_trim``), at
    most once per ``period_s`` for the whole process, whichever node asks; whether it ran. A
    cycle frees as much as it allocates, but the arenas of the many threads of an executor keep
    the holes between live blocks resident, so without this a node's resident memory creeps up
    by a few MB in its first minute. Where there is no glibc it does nothing."""
    if period_s is None:
        try:
            period_s = float(os.environ.get("AFFORDANCE_HEAP_TRIM_S", HEAP_TRIM_PERIOD_S))
        except ValueError:
            period_s = HEAP_TRIM_PERIOD_S
    if not period_s > 0:
        return False
    with _heap_lock:
        if now_s - _heap["last"] < period_s:
            return False
        _heap["last"] = now_s
        if _heap["libc"] is None:
            try:
                _heap["libc"] = ctypes.CDLL(None).malloc_trim      # the process's own C library
            except (OSError, AttributeError):
                _heap["libc"] = False
        if not _heap["libc"]:
            return False
        _heap["libc"](0)
        return True
