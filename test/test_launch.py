"""The launch file, read as source (the launch packages are not installed here): its arguments,
what they set on the nodes, the layouts it offers, and that every file it names is installed."""

from __future__ import annotations

import ast
import re
from pathlib import Path

from affordance_predictor.ros.grasp_node import GraspNode
from affordance_predictor.ros.place_node import PlaceNode
from affordance_predictor.ros.predictor_node import PredictorNode

ROOT = Path(__file__).resolve().parents[1]
LAUNCH = ROOT / "launch" / "affordance_predictor.launch.py"
TREE = ast.parse(LAUNCH.read_text())
NODE_PARAMETERS = set(PlaceNode.all_parameters()) | set(GraspNode.all_parameters()) | set(
    PredictorNode.all_parameters()) | {"use_sim_time"}


def _calls(name: str) -> list[ast.Call]:
    return [n for n in ast.walk(TREE) if isinstance(n, ast.Call)
            and (getattr(n.func, "id", None) == name or getattr(n.func, "attr", None) == name)]


def _kw(call: ast.Call, key: str):
    return next((k.value for k in call.keywords if k.arg == key), None)


def _arguments() -> dict[str, ast.Call]:
    return {c.args[0].value: c for c in _calls("DeclareLaunchArgument")}


def test_the_arguments_a_user_expects():
    args = _arguments()
    assert set(args) == {"use_sim_time", "params_file", "namespace", "models_dir", "scene_file", "layout"}
    for name, call in args.items():
        assert _kw(call, "description") is not None and _kw(call, "default_value") is not None, name
    assert ast.literal_eval(_kw(args["use_sim_time"], "default_value")) == "false"
    layout = args["layout"]
    assert ast.literal_eval(_kw(layout, "default_value")) == "suite"
    assert "LAYOUTS" in ast.unparse(_kw(layout, "choices"))


def test_the_default_parameter_file_is_the_installed_one():
    default = ast.unparse(_kw(_arguments()["params_file"], "default_value"))
    assert "FindPackageShare" in default and "'config'" in default and "'affordance_predictor.yaml'" in default
    setup = (ROOT / "setup.py").read_text()
    assert '(f"share/{PACKAGE}/config", glob("config/*.yaml") + glob("config/*.rviz"))' in setup
    assert (ROOT / "config" / "affordance_predictor.yaml").is_file()
    assert '(f"share/{PACKAGE}/launch", glob("launch/*.py"))' in setup


def test_launch_values_reach_node_parameters_that_exist():
    """Every override the launch file writes is a parameter of the nodes (or rclpy's
    use_sim_time), typed so that 'true' becomes a bool, and every node gets the parameter file."""
    overrides = next(n for n in ast.walk(TREE) if isinstance(n, ast.Assign) and n.targets[0].id == "overrides")
    keys = {k.value for k in overrides.value.keys}
    assert keys <= NODE_PARAMETERS and {"use_sim_time", "models_dir", "scene_file"} <= keys
    for key, value in zip(overrides.value.keys, overrides.value.values):
        assert ast.unparse(value).startswith("ParameterValue(") and "value_type=" in ast.unparse(value), key.value
    params = next(n for n in ast.walk(TREE) if isinstance(n, ast.Assign) and n.targets[0].id == "params")
    assert "LaunchConfiguration('params_file')" in ast.unparse(params.value)


def test_both_layouts_start_installed_executables_in_the_namespace():
    import importlib.metadata as md

    scripts = {ep.name for ep in md.distribution("affordance_predictor").entry_points if ep.group == "console_scripts"}
    nodes = _calls("Node")
    executables = set()
    for call in nodes:
        exe = _kw(call, "executable")
        executables.add(ast.unparse(exe))
        assert "LaunchConfiguration('namespace')" == ast.unparse(_kw(call, "namespace"))
        assert ast.unparse(_kw(call, "parameters")) == "params"
        assert "layout_is(" in ast.unparse(_kw(call, "condition"))
    assert "'affordance_suite'" in executables and "exe" in executables
    listed = next(n for n in ast.walk(TREE) if isinstance(n, ast.Assign) and n.targets[0].id == "NODES")
    assert set(ast.literal_eval(listed.value)) | {"affordance_suite"} <= scripts
    # The suite must not be given a node name: it would rename all three of its nodes.
    suite = next(c for c in nodes if ast.unparse(_kw(c, "executable")) == "'affordance_suite'")
    assert _kw(suite, "name") is None


def test_the_rviz_config_shows_topics_the_nodes_publish_with_matching_qos():
    import yaml

    config = yaml.safe_load((ROOT / "config" / "affordance_predictor.rviz").read_text())
    manager = config["Visualization Manager"]
    assert manager["Global Options"]["Fixed Frame"] == "world"
    topics = {}
    for display in manager["Displays"]:
        t = display.get("Topic") or display.get("Description Topic")
        if t is not None:
            topics[t["Value"]] = t
    published = set()
    for path in (ROOT / "affordance_predictor" / "ros").glob("*_node.py"):
        published |= {"/" + m for m in re.findall(r'create_publisher\([A-Za-z0-9]+, "([a-z_/]+)"', path.read_text())}
    assert set(topics) <= published, sorted(set(topics) - published)
    assert {"/human_description", "/predicted_motion/markers", "/predicted_motion/links",
            "/affordance/place/markers"} <= set(topics)
    # The description is latched: a viewer needs transient local to get it after the node started.
    assert topics["/human_description"]["Durability Policy"] == "Transient Local"
    assert all(t["Reliability Policy"] == "Reliable" for t in topics.values())     # as the nodes publish
