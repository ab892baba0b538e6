"""The ROS 2 package: package.xml, colcon build, and `ros2 run`-style executable lookup."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "affordance_predictor"


def console_scripts() -> list[str]:
    eps = metadata.distribution(PACKAGE).entry_points
    return sorted(ep.name for ep in eps if ep.group == "console_scripts")


def test_package_xml_validates_and_declares_ros_dependencies():
    from catkin_pkg.package import parse_package

    pkg = parse_package(str(ROOT / "package.xml"))
    pkg.validate()
    assert pkg.name == PACKAGE and pkg.package_format == 3
    assert pkg.get_build_type() == "ament_python"
    deps = {d.name for d in pkg.exec_depends}
    used = {"rclpy", "sensor_msgs", "geometry_msgs", "trajectory_msgs", "nav_msgs",
            "visualization_msgs", "diagnostic_msgs", "std_msgs", "rosgraph_msgs"}
    assert used <= deps, f"missing exec_depend: {sorted(used - deps)}"


def test_every_message_package_imports():
    for module in ("rclpy", "sensor_msgs.msg", "geometry_msgs.msg", "trajectory_msgs.msg", "nav_msgs.msg",
                   "visualization_msgs.msg", "diagnostic_msgs.msg", "std_msgs.msg", "rosgraph_msgs.msg"):
        __import__(module)


def test_console_scripts_declared():
    assert "affordance-predictor" in console_scripts()


@pytest.fixture(scope="module")
def colcon_install(tmp_path_factory):
    colcon = shutil.which("colcon", path=str(Path(sys.executable).parent)) or shutil.which("colcon")
    if colcon is None:
        pytest.fail("colcon is not installed: pip install colcon-common-extensions (the Makefile does)")
    ws = tmp_path_factory.mktemp("ws")
    src = ws / "src" / PACKAGE
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(
        ".venv", ".git", "out", "data", "build", "install", "log", "*.egg-info", "__pycache__", ".pytest_cache"))
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}:{os.environ['PATH']}")
    proc = subprocess.run([colcon, "build", "--base-paths", "src"], cwd=ws, env=env,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return ws / "install"


def test_colcon_builds_an_ament_python_package(colcon_install):
    # colcon made the ament index entry and the hook that sets AMENT_PREFIX_PATH, which only
    # happens when it recognised the package as ros.ament_python.
    prefix = colcon_install / PACKAGE
    assert (prefix / "share/ament_index/resource_index/packages" / PACKAGE).is_file()
    assert (prefix / "share" / PACKAGE / "package.xml").is_file()
    assert (prefix / "share" / PACKAGE / "config" / "affordance_predictor.yaml").is_file()
    hooks = list((prefix / "share" / PACKAGE / "hook").glob("ament_prefix_path.*"))
    assert hooks, "no ament_prefix_path hook: colcon did not build it as ament_python"


def test_executables_resolve_like_ros2_run(colcon_install):
    from ament_index_python.packages import get_package_prefix

    os.environ["AMENT_PREFIX_PATH"] = str(colcon_install / PACKAGE)
    try:
        prefix = Path(get_package_prefix(PACKAGE))
    finally:
        os.environ.pop("AMENT_PREFIX_PATH")
    assert prefix == colcon_install / PACKAGE
    for exe in console_scripts():
        path = prefix / "lib" / PACKAGE / exe
        assert path.is_file() and os.access(path, os.X_OK), f"{exe} not in lib/{PACKAGE}"
        env = dict(os.environ, PYTHONPATH=str(next((prefix / "lib").glob("python3*/site-packages"))))
        proc = subprocess.run([str(path), "--help"], capture_output=True, text=True, timeout=120, env=env)
        assert proc.returncode == 0, proc.stderr
        assert "usage" in proc.stdout.lower()
    # The package data (URDF, scene) is installed with it.
    site = next((prefix / "lib").glob("python3*/site-packages"))
    assert (site / PACKAGE / "resources" / "human.urdf").is_file()
    assert (site / PACKAGE / "resources" / "default_room.yaml").is_file()
