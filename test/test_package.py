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


#: Where each imported top-level module comes from: its rosdep key.
ROSDEP_KEY = {
    "rclpy": "rclpy", "rcl_interfaces": "rcl_interfaces", "builtin_interfaces": "builtin_interfaces",
    "std_msgs": "std_msgs", "sensor_msgs": "sensor_msgs", "geometry_msgs": "geometry_msgs",
    "trajectory_msgs": "trajectory_msgs", "nav_msgs": "nav_msgs", "visualization_msgs": "visualization_msgs",
    "diagnostic_msgs": "diagnostic_msgs", "rosgraph_msgs": "rosgraph_msgs", "launch": "launch",
    "launch_ros": "launch_ros", "ament_index_python": "ament_index_python", "pinocchio": "pinocchio",
    "numpy": "python3-numpy", "scipy": "python3-scipy", "yaml": "python3-yaml", "h5py": "python3-h5py",
    "matplotlib": "python3-matplotlib", "tqdm": "python3-tqdm", "pytest": "python3-pytest",
    "hypothesis": "python3-hypothesis", "catkin_pkg": "python3-catkin-pkg",
}
#: Keys that resolve on Jazzy: the ROS packages of the jazzy distribution, and the rosdep keys of
#: rosdistro's python.yaml that install a Ubuntu 24.04 package. (python3-torch resolves on
#: jammy only; python3-pytorch-pip was retired; mcap and rosbags have no key.)
JAZZY_KEYS = {
    "rclpy", "rcl_interfaces", "builtin_interfaces", "std_msgs", "sensor_msgs", "geometry_msgs", "trajectory_msgs",
    "nav_msgs", "visualization_msgs", "diagnostic_msgs", "rosgraph_msgs", "launch", "launch_ros",
    "ament_index_python", "pinocchio", "python3-numpy", "python3-scipy", "python3-yaml", "python3-h5py",
    "python3-matplotlib", "python3-tqdm", "python3-pytest", "python3-hypothesis", "python3-catkin-pkg",
}
#: Imported modules with no Jazzy key: installed from PyPI (requirements.txt), by distribution name.
PIP_ONLY = {"torch": "torch", "mcap": "mcap", "mcap_ros2": "mcap-ros2-support", "rosbags": "rosbags"}


def _imports(paths) -> set[str]:
    """Top-level modules imported anywhere in these files (also inside functions)."""
    import ast

    found = set()
    for path in paths:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                found |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
                found.add(node.module.split(".")[0])
    return {m for m in found if m not in sys.stdlib_module_names and m != PACKAGE}


def _package():
    from catkin_pkg.package import parse_package

    pkg = parse_package(str(ROOT / "package.xml"))
    pkg.validate()
    return pkg


def test_package_xml_validates():
    pkg = _package()
    assert pkg.name == PACKAGE and pkg.package_format == 3
    assert pkg.get_build_type() == "ament_python"


def test_package_xml_declares_what_the_package_imports_with_keys_that_resolve_on_jazzy():
    pkg = _package()
    run = {d.name for d in pkg.exec_depends}
    test = {d.name for d in pkg.test_depends}
    assert not (run | test) - JAZZY_KEYS, f"keys that do not resolve on Jazzy: {sorted((run | test) - JAZZY_KEYS)}"
    runtime = _imports(list((ROOT / PACKAGE).rglob("*.py")) + list((ROOT / "launch").glob("*.py")))
    local = {p.stem for p in (ROOT / "test").glob("*.py")}
    tests = _imports(list((ROOT / "test").glob("*.py"))) - runtime - local
    unknown = (runtime | tests) - set(ROSDEP_KEY) - set(PIP_ONLY)
    assert not unknown, f"imports with no known source: {sorted(unknown)} (add a rosdep key or a pip-only entry)"
    need_run = {ROSDEP_KEY[m] for m in runtime if m in ROSDEP_KEY}
    need_test = {ROSDEP_KEY[m] for m in tests if m in ROSDEP_KEY}
    assert need_run <= run, f"imported but not exec_depend: {sorted(need_run - run)}"
    assert need_test <= run | test, f"imported by the tests but not declared: {sorted(need_test - run - test)}"
    assert run <= need_run, f"exec_depend that nothing imports: {sorted(run - need_run)}"
    # What has no key is installed by pip, pinned in requirements.txt and named in the README.
    pinned = {line.split("==")[0].split("[")[0].strip() for line in (ROOT / "requirements.txt").read_text().splitlines()
              if line.strip() and not line.startswith("#")}
    readme = (ROOT / "README.md").read_text()
    for module, dist in PIP_ONLY.items():
        if module in runtime:
            assert dist in pinned, f"{dist} is not pinned in requirements.txt"
            assert f"`{dist}`" in readme, f"the README does not name the pip-only dependency {dist}"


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
    # What the launch file's default params_file and `rviz2 -d` point at.
    assert (prefix / "share" / PACKAGE / "config" / "affordance_predictor.rviz").is_file()
    assert (prefix / "share" / PACKAGE / "launch" / "affordance_predictor.launch.py").is_file()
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
    # And the solver's C loops were built with it (the extension is optional: a build that
    # failed, say for a missing header, would leave the package on the slower TorchScript passes).
    assert list((site / PACKAGE / "motion").glob("_kernels*.so")), "colcon build did not build motion/_kernels"

