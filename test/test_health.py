"""What /diagnostics says once a second (``online.health``): levels, messages and values."""

from __future__ import annotations

import numpy as np

from affordance_predictor.online.health import ERROR, OK, WARN, Health, parse_series


def _report(h, **kw):
    args = dict(newest_input_s=100.0, now_s=100.1, since_input_s=0.02, errors_total=0)
    args.update(kw)
    return h.report(1.0, **args)


def test_a_healthy_second_is_ok_with_rate_latency_and_outcomes():
    h = Health()
    for k in range(20):
        h.cycle(OK, f"conditioned on the grasp goal at step {k + 1}" if k < 12 else "no fresh goal: unconditioned",
                {"goal": "grasp"}, latency_ms=10.0 + k, input_age_s=0.01, series={"objective": k * 0.1})
    level, message, values = _report(h)
    assert level == OK and message.startswith("no fresh goal")
    assert values["cycle rate Hz"] == 20.0 and values["cycles in the last period"] == 20
    assert values["cycle latency max ms"] == 29.0 and values["input age s"] == 0.1
    assert "conditioned on the grasp goal at step N: 12" in values["outcomes in the last period"]
    assert len(parse_series(values["cycle latencies ms (last period)"])) == 20
    assert parse_series(values["objective (last period)"])[3] == 0.3 and values["goal"] == "grasp"
    # The next period starts empty.
    assert _report(h)[2]["cycles in the last period"] == 0


def test_stale_input_warns_and_says_how_to_replay_a_bag():
    h = Health()
    h.cycle(OK, "next grasp: cup")
    level, message, values = _report(h, newest_input_s=1.7e9, now_s=1.79e9)
    assert level == WARN and "stale input" in message and "use_sim_time" in message and "next grasp" in message
    assert values["input age s"] > 1e7


def test_no_input_and_failing_cycles_are_errors():
    h = Health()
    level, message, _ = _report(h, newest_input_s=None, since_input_s=None)
    assert level == ERROR and "waiting for skeleton data" in message
    level, message, _ = _report(h, since_input_s=3.0)
    assert level == ERROR and "no skeleton sample" in message and "3.0 s" in message
    h.cycle(OK, "fine")
    level, message, _ = _report(h, errors_total=2)
    assert level == ERROR and "2 cycles failed" in message
    # Counted once: the next period without new failures is OK again.
    h.cycle(OK, "fine")
    assert _report(h, errors_total=2)[0] == OK


def test_node_problems_and_warning_cycles_raise_the_level():
    h = Health()
    h.cycle(WARN, "no pose history for cup")
    assert _report(h)[0] == WARN
    h.cycle(OK, "conditioned on the place goal at step 30")
    level, message, _ = _report(h, problems=[(WARN, "3 of 20 goal solves in the last period cut by the time budget")])
    assert level == WARN and message.startswith("3 of 20") and message.endswith("step 30")


def test_a_note_is_said_once_and_is_not_a_cycle():
    h = Health()
    h.note(WARN, "waiting for 1 s of skeleton data")
    level, message, values = _report(h)
    assert level == WARN and "waiting for 1 s" in message and values["cycles in the last period"] == 0
    assert _report(h)[0] == OK


def test_freed_heap_goes_back_at_most_once_a_period(monkeypatch):
    from affordance_predictor.online import health

    monkeypatch.delenv("AFFORDANCE_HEAP_TRIM_S", raising=False)
    monkeypatch.setitem(health._heap, "last", -np.inf)
    calls = []
    monkeypatch.setitem(health._heap, "libc", lambda pad: calls.append(pad) or 1)
    assert health.release_free_heap(100.0) and calls == [0]
    assert not health.release_free_heap(105.0) and calls == [0]       # within the period: not again
    assert health.release_free_heap(100.0 + health.HEAP_TRIM_PERIOD_S) and calls == [0, 0]
    monkeypatch.setenv("AFFORDANCE_HEAP_TRIM_S", "0")                  # off
    assert not health.release_free_heap(1000.0) and calls == [0, 0]
    monkeypatch.setenv("AFFORDANCE_HEAP_TRIM_S", "60")
    assert health.release_free_heap(1050.0) and not health.release_free_heap(1109.0)
    assert health.release_free_heap(1110.0) and calls == [0, 0, 0, 0]
    # Without the C library's malloc_trim (not glibc) it does nothing, and says so.
    monkeypatch.delenv("AFFORDANCE_HEAP_TRIM_S")
    monkeypatch.setitem(health._heap, "libc", False)
    assert not health.release_free_heap(2000.0)
