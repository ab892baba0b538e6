"""Shared fixtures and tolerance helpers."""

from __future__ import annotations

import os
import signal
from contextlib import contextmanager

import numpy as np
import pytest


def assert_close(actual, expected, atol: float, what: str = "") -> None:
    actual, expected = np.asarray(actual, dtype=float), np.asarray(expected, dtype=float)
    err = float(np.max(np.abs(actual - expected))) if actual.size else 0.0
    assert actual.shape == expected.shape, f"{what}: shape {actual.shape} != {expected.shape}"
    assert err <= atol, f"{what}: max abs error {err:.3e} > {atol:.1e}"


@pytest.fixture(scope="session")
def body():
    from affordance_predictor.body import HumanBody

    return HumanBody.from_urdf()


@pytest.fixture(scope="session")
def scene():
    from affordance_predictor.scene import load_scene

    return load_scene()


@pytest.fixture
def rng():
    return np.random.default_rng(1234)


@contextmanager
def ros_domain(domain_id: str):
    """An rclpy context on a DDS domain of its own (rclpy reads ``ROS_DOMAIN_ID`` when the
    context starts); afterwards the context is shut down and the variable restored."""
    import rclpy

    saved = os.environ.get("ROS_DOMAIN_ID")
    os.environ["ROS_DOMAIN_ID"] = domain_id
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)
        if saved is None:
            os.environ.pop("ROS_DOMAIN_ID", None)
        else:
            os.environ["ROS_DOMAIN_ID"] = saved


@contextmanager
def spinning(executor):
    """``executor`` spun in a thread of its own (``spin_once`` until a flag says stop); the
    thread is joined and the executor shut down afterwards. Shutting an executor down while
    another thread sits in its ``spin()`` can leave that thread spinning at full speed."""
    import threading

    from affordance_predictor.ros.run import spin_until

    flag = threading.Event()
    thread = threading.Thread(target=spin_until, args=(executor, flag), daemon=True)
    thread.start()
    try:
        yield thread
    finally:
        flag.set()
        thread.join(timeout=5.0)
        executor.shutdown()


def stop(proc, timeout: float = 20.0) -> int:
    """SIGINT a node or player process and wait for it; killed if it is still running then (a
    wait that times out still raises). Its exit code."""
    proc.send_signal(signal.SIGINT)
    try:
        return proc.wait(timeout=timeout)
    finally:
        if proc.poll() is None:
            proc.kill()
