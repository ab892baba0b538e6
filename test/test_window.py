"""The nodes' input buffers (``online.window``): when cycles run, time jumping back, and
hostile input that must be refused with an ``InputError`` and nothing else."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from affordance_predictor.body import HumanBody
from affordance_predictor.online.inputs import InputError
from affordance_predictor.online.window import CONFIRM_S, MocapBuffers, TickRule, stamp_ns

T0 = 1_700_000_000


@pytest.fixture(scope="module")
def body():
    return HumanBody.from_urdf()


def _feed(buffers, body, seconds: float, start: float, hz: float = 120.0) -> list[int]:
    """A still person sampled at ``hz`` from ``start`` (s after T0); the ticks that started cycles."""
    names, q = list(body.joint_names), [float(v) for v in body.neutral()]
    ticks = []
    for k in range(int(seconds * hz)):
        t_ns = stamp_ns(T0, 0) + int(round((start + k / hz) * 1e9))
        tick = buffers.add_skeleton(names, q, t_ns // 1_000_000_000, t_ns % 1_000_000_000)
        if tick is not None:
            ticks.append(tick)
    return ticks


def test_a_cycle_starts_on_the_first_sample_of_each_period():
    rule = TickRule(20.0)
    assert rule(0) == 0 and rule(49_999_999) is None and rule(50_000_000) == 1
    assert rule(120_000_000) == 2 and rule(130_000_000) is None    # a gap: the next period present
    assert rule(10) is None                                         # an old stamp starts nothing


def test_cycles_follow_the_data_at_20_hz_whatever_the_sample_rate(body):
    for hz in (120.0, 1200.0, 97.0):
        ticks = _feed(MocapBuffers(body), body, 3.0, 0.0, hz)
        assert abs(len(ticks) - 60) <= 1 and np.all(np.diff(ticks) >= 1), hz


def test_the_window_is_what_had_arrived_up_to_the_sample_that_started_the_cycle(body):
    buffers = MocapBuffers(body)
    _feed(buffers, body, 1.2, 0.0)
    tick, stamp = buffers.trigger
    before = buffers.window()
    names, q = list(body.joint_names), [float(v) + 0.1 for v in body.neutral()]
    newest = buffers.skeleton.newest_stamp                               # after the trigger, same period
    later = stamp_ns(T0, 0) + int(round((newest - T0 + 0.004) * 1e9))  # arrives while the cycle runs
    assert buffers.add_skeleton(names, q, later // 10**9, later % 10**9) is None
    after = buffers.window()
    assert after.stamp == before.stamp and np.array_equal(after.q, before.q)


def test_a_stamp_far_ahead_is_refused_while_the_stream_goes_on(body):
    buffers = MocapBuffers(body)
    _feed(buffers, body, 2.0, 0.0)
    names, q = list(body.joint_names), [float(v) for v in body.neutral()]
    with pytest.raises(InputError, match="after the previous one"):
        buffers.add_skeleton(names, q, T0 + 3600, 0)
    assert len(_feed(buffers, body, 1.0, 2.0)) >= 19 and buffers.window().stamp < T0 + 3.1


def test_a_looped_stream_starts_a_new_timeline(body):
    buffers = MocapBuffers(body, ["cup 1"])
    jumps = []
    buffers.reset_listeners.append(jumps.append)
    first = _feed(buffers, body, 3.0, 0.0)
    assert buffers.window() is not None
    names, q = list(body.joint_names), [float(v) for v in body.neutral()]
    # One stray old stamp is refused and changes nothing.
    with pytest.raises(InputError, match="before the previous one"):
        buffers.add_skeleton(names, q, T0, 0)
    assert not jumps and buffers.window() is not None
    _feed(buffers, body, 0.1, 3.0)                   # the stream goes on
    # Old stamps interleaved with the stream, however many, are refused and change nothing.
    for k in range(60):
        with pytest.raises(InputError):
            buffers.add_skeleton(names, q, T0, int(k / 120 * 1e9))
        _feed(buffers, body, 1 / 120, 3.1 + k / 120)
    assert not jumps and buffers.window() is not None
    # The bag starts again (the old stream stops): refused for CONFIRM_S, then a new timeline.
    refused = int(CONFIRM_S * 120)
    for k in range(refused):
        with pytest.raises(InputError):
            buffers.add_skeleton(names, q, T0, int(k / 120 * 1e9))
    second = _feed(buffers, body, 3.0, refused / 120)
    assert len(jumps) == 1 and jumps[0] == pytest.approx(3.6 - refused / 120, abs=0.03)
    assert buffers.timelines == 2 and len(second) >= 59 and second[0] <= first[0] + 1 + int(CONFIRM_S * 20)
    win = buffers.window()
    assert win is not None and win.stamp < T0 + 3.6 and win.poses == {}
    buffers.add_pose("cup 1", (1.0, 2.0, 0.7), (0, 0, 0, 1), win.stamp)   # object stamps start again too
    assert "cup 1" in buffers.window().poses


names_st = st.lists(st.one_of(st.sampled_from(HumanBody.from_urdf().joint_names),
                              st.text(min_size=0, max_size=300)), min_size=0, max_size=200)
values_st = st.lists(st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**6, 10**6)),
                     min_size=0, max_size=200)
stamps_st = st.tuples(st.integers(-5, 2**31 - 1), st.integers(-5, 2 * 10**9))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(names=names_st, values=values_st, stamp=stamps_st, good_names=st.booleans())
def test_hostile_skeletons_raise_input_errors_only(body, names, values, stamp, good_names):
    buffers = MocapBuffers(body)
    _feed(buffers, body, 1.1, 0.0)
    before = buffers.window()
    if good_names:                  # the right layout with hostile values
        names = list(body.joint_names)
        values = (values + [0.0] * 66)[:66]
    try:
        buffers.add_skeleton(names, values, *stamp)
    except InputError:
        # Refused: nothing changed.
        win = buffers.window()
        assert win.stamp == before.stamp and np.array_equal(win.q, before.q)
        return
    # Taken (a full, finite sample): a window, if its stamp leaves 1 s of history, of finite values.
    win = buffers.window()
    assert win is None or (np.isfinite(win.q).all() and np.isfinite(win.links).all())


@settings(max_examples=300, deadline=None)
@given(position=st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=3, max_size=3),
       quaternion=st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=4, max_size=4),
       stamp=st.floats(allow_nan=True, allow_infinity=True), name=st.text(max_size=50))
def test_hostile_poses_raise_input_errors_only(position, quaternion, stamp, name):
    buffers = MocapBuffers(_BODY, ["cup 1"])
    for n in (name, "cup 1"):
        try:
            buffers.add_pose(n, position, quaternion, stamp)
        except InputError:
            continue
        pose = buffers.objects["cup 1"].newest
        if n == "cup 1":
            assert pose is not None and np.isfinite(pose).all() and math.isclose(np.linalg.norm(pose[3:]), 1.0,
                                                                                 rel_tol=1e-6)


_BODY = HumanBody.from_urdf()


def test_the_window_fk_reuses_samples_and_follows_the_body_scale(body):
    """``Kinematics`` keeps recent samples' FK: every window's links equal Pinocchio's on its
    own samples, consecutive windows compute little more than their new samples, and a new
    scale is not answered from the old one's results."""
    from affordance_predictor.data.history import HISTORY_LINKS
    from affordance_predictor.online.window import Kinematics

    kin = Kinematics(HumanBody.from_urdf())
    rng = np.random.default_rng(3)
    stream = body.neutral() + 0.005 * np.cumsum(rng.normal(size=(400, body.nq)), 0)
    computed = []
    original = kin.body.positions
    kin.body.positions = lambda q, links: computed.append(len(q)) or original(q, links)
    end = 114
    for shift in [6, 5, 7, 6] * 10:          # 120 Hz samples, 20 Hz windows of 20, the tick's phase moving
        q = stream[end - 114:end + 1:6]
        assert np.allclose(kin.links(q), original(q, HISTORY_LINKS), atol=1e-12)
        end += shift
    assert computed[0] == 20 and np.mean(computed[8:]) <= 2.0, computed
    kin.set_scale({"rElbowTransZ": kin.body.scale["rElbowTransZ"] - 0.05})
    assert np.allclose(kin.links(q), original(q, HISTORY_LINKS), atol=1e-12)
    assert not np.allclose(kin.links(q), body.positions(q, HISTORY_LINKS))
