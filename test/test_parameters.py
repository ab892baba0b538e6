"""Node parameters: the shipped parameter file, start-up checks, and what may change at run time."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from affordance_predictor.ros.common import RANGES, check_parameter, parameter_descriptor
from affordance_predictor.ros.grasp_node import GraspNode
from affordance_predictor.ros.place_node import PlaceNode
from affordance_predictor.ros.predictor_node import PredictorNode

ROOT = Path(__file__).resolve().parents[1]
PARAMS_FILE = ROOT / "config" / "affordance_predictor.yaml"
NODES = {"place_node": PlaceNode, "grasp_node": GraspNode, "predictor_node": PredictorNode}


def _env():
    return dict(os.environ, ROS_DOMAIN_ID=str(180 + os.getpid() % 50), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")


def _exe(name):
    return os.path.join(os.path.dirname(sys.executable), name)


def test_the_parameter_file_lists_every_parameter_with_its_default():
    shipped = yaml.safe_load(PARAMS_FILE.read_text())
    assert set(shipped) == set(NODES)
    for name, cls in NODES.items():
        values = shipped[name]["ros__parameters"]
        declared = {k: d for k, (d, _) in cls.all_parameters().items()}
        assert values == declared, name
        assert all(type(values[k]) is type(declared[k]) for k in declared), name
    # Live parameters are marked as such in the file's comments, the others are not.
    text = PARAMS_FILE.read_text()
    for name in PredictorNode.LIVE_PARAMETERS:
        comment = text.split(f"    {name}:")[0].rsplit("\n    #", 1)[-1]
        assert "[live]" in comment, name


@pytest.mark.parametrize("name, value, default, ok", [
    ("rate_hz", 20, 20.0, True),            # an integer where a float is expected
    ("rate_hz", 0.0, 20.0, False),
    ("rate_hz", "fast", 20.0, False),
    ("threads", 2.5, 1, False),
    ("threads", 0, 1, False),
    ("alpha2", 0.0, 30.0, False),
    ("alpha3", 0.0, 30.0, True),
    ("alpha1", -1.0, 1.0, False),
    ("controls", "late", "ramp", False),
    ("point_estimate", "mode", "expected", True),
    ("grasp_head", "vonmises", "gaussian", False),
    ("max_iterations", 0, 4, True),
    ("max_iterations", True, 4, False),     # a bool is not an integer here
    ("solve_budget_ms", 0, 20.0, True),
    ("goal_timeout_s", 0.0, 0.5, False),
    ("rate_hz", 500.0, 20.0, False),
    ("alpha3", 2e4, 30.0, False),
    ("solve_budget_ms", 1000, 20.0, True),
    ("place_heading", "stance", "both", True),
    ("place_heading", "left", "both", False),
    ("place_lateral_m", 0.6, 0.12, False),
    ("grasp_dwell_s", 0.0, 0.25, True),
    ("place_dwell_s", -0.1, 0.1, False),
    ("place_dwell_after_s", 1.5, 0.0, False),
])
def test_parameter_checks(name, value, default, ok):
    reason = check_parameter(name, value, default)
    assert (reason is None) == ok, reason
    if not ok:
        assert name in reason


def test_every_numeric_parameter_declares_the_range_its_check_enforces():
    """What ``ros2 param describe`` and rqt show is what a change is checked against."""
    for cls in NODES.values():
        for name, (default, description) in cls.all_parameters().items():
            d = parameter_descriptor(name, default, description, read_only=False)
            if isinstance(default, bool) or not isinstance(default, (int, float)):
                assert not d.floating_point_range and not d.integer_range, name
                continue
            assert name in RANGES, f"{name} has no declared range"
            ranges = d.floating_point_range if isinstance(default, float) else d.integer_range
            assert len(ranges) == 1, name
            lo, hi = ranges[0].from_value, ranges[0].to_value
            assert lo <= default <= hi, name
            assert check_parameter(name, hi, default) is None, name
            over = hi + (1 if isinstance(default, int) else 0.01 * abs(hi) + 0.01)
            assert check_parameter(name, type(default)(over), default) is not None, name
            under = lo - (1 if isinstance(default, int) else 0.01 * abs(lo) + 0.01)
            assert check_parameter(name, type(default)(under), default) is not None, name


def test_a_parameter_file_and_integers_for_floats_are_taken(tmp_path):
    """Start-up values from --params-file and -p reach the node, an integer where a float is
    expected included (alpha3:=10)."""
    shipped = yaml.safe_load(PARAMS_FILE.read_text())
    shipped["predictor_node"]["ros__parameters"]["controls"] = "uniform"
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump(shipped))
    proc = subprocess.Popen([_exe("predictor_node"), "--ros-args", "--params-file", str(path), "-p", "alpha3:=10"],
                            env=_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        out = ""
        deadline = time.time() + 60
        while "controls=" not in out and time.time() < deadline and proc.poll() is None:
            out += proc.stdout.readline()
        assert "alpha3=10" in out and "controls=uniform" in out, out
    finally:
        proc.terminate()
        proc.wait(timeout=20)


@pytest.mark.parametrize("exe, args, reason", [
    ("place_node", ["-p", "point_estimate:=best"], "point_estimate must be one of"),
    ("grasp_node", ["-p", "rate_hz:=0.0"], "rate_hz must be within [1, 120]"),
    ("predictor_node", ["-p", "alpha2:=0.0"], "alpha2 must be > 0"),
    ("affordance_suite", ["-p", "threads:=zero"], "threads must be an integer"),
])
def test_bad_start_up_values_stop_the_node_with_the_reason(exe, args, reason):
    proc = subprocess.run([_exe(exe), "--ros-args", *args], env=_env(), capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert "cannot start" in proc.stderr and reason in proc.stderr, proc.stderr[-2000:]
