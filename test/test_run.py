"""The node entry points stop cleanly on a signal, whichever way rclpy reports it, and do not
hide a real failure."""

from __future__ import annotations

import os

import pytest
import rclpy
from rclpy._rclpy_pybind11 import RCLError

from affordance_predictor.ros import run


@pytest.fixture(autouse=True)
def _own_domain(monkeypatch):
    """run_node starts rclpy's default context, which reads these: on this host, on this
    process's domain, and the variables as they were afterwards."""
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    monkeypatch.setenv("ROS_DOMAIN_ID", str(20 + os.getpid() % 80))


class _Node:
    """Stands in for a node class: run_node makes it, spins it and destroys it."""
    destroyed = 0

    def destroy_node(self):
        type(self).destroyed += 1


def test_a_signal_while_the_executor_builds_its_wait_set_is_a_clean_stop(monkeypatch):
    """SIGINT shuts the context down; landing between two waits, rclpy then raises RCLError
    ("the given context is not valid") instead of ExternalShutdownException."""
    def spin(node):
        rclpy.shutdown()                     # what rclpy's signal handler does
        raise RCLError("failed to initialize wait set: the given context is not valid")

    monkeypatch.setattr(run.rclpy, "spin", spin)
    before = _Node.destroyed
    assert run.run_node(_Node, args=[]) == 0
    assert _Node.destroyed == before + 1 and not rclpy.ok()


def test_a_runtime_error_while_running_is_not_swallowed(monkeypatch):
    def spin(node):
        raise RuntimeError("a real failure")

    monkeypatch.setattr(run.rclpy, "spin", spin)
    before = _Node.destroyed
    with pytest.raises(RuntimeError, match="a real failure"):
        run.run_node(_Node, args=[])
    assert _Node.destroyed == before + 1 and not rclpy.ok()     # destroyed and shut down on the way out
