"""The package's import graph: the runtime (``online/``, ``ros/``) reaches no training,
dataset or evaluation code, and no two modules import each other, directly or around a loop.

Read from the source (every ``import``, also those inside functions, which run as soon as the
function does), so the check needs no ROS and imports nothing."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = "affordance_predictor"
ROOT = Path(__file__).resolve().parents[1] / PACKAGE
#: Modules a node process must never load: training loops and datasets, the evaluations, the
#: generator and the CLI.
TRAINING = ("training", "affordance.pipeline", "affordance.dataset", "affordance.place", "affordance.grasp",
            "affordance.evaluate", "motion.pipeline", "motion.data", "motion.contact", "motion.stance",
            "motion.evaluate", "data.windows", "evaluation", "sim", "cli")


def _modules() -> dict[str, Path]:
    out = {}
    for path in ROOT.rglob("*.py"):
        parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _with_parents(name: str, importer: str) -> list[str]:
    """A module and the packages above it (importing it runs their ``__init__``), except the
    importer's own packages (they are being imported already)."""
    parts = name.split(".")
    above = [".".join(parts[:i]) for i in range(1, len(parts) + 1) if ".".join(parts[:i]) in MODULES]
    return [p for p in above if not (importer == p or importer.startswith(p + "."))]


def imports_of(module: str) -> set[str]:
    """The package modules that ``module`` imports (anywhere in its file)."""
    path = MODULES[module]
    package = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                base = ".".join(base + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            names = [base] + [f"{base}.{a.name}" for a in node.names]
        else:
            continue
        for name in names:
            if name.split(".")[0] == PACKAGE and name in MODULES:
                found.update(_with_parents(name, module))
    found.discard(module)
    return found


GRAPH = {m: imports_of(m) for m in MODULES}


def reachable(start: str) -> set[str]:
    seen, todo = set(), [start]
    while todo:
        m = todo.pop()
        for n in GRAPH[m]:
            if n not in seen:
                seen.add(n)
                todo.append(n)
    return seen


def _is_training(module: str) -> bool:
    rel = module[len(PACKAGE) + 1:]
    return any(rel == t or rel.startswith(t + ".") for t in TRAINING)


def test_the_graph_is_read():
    """The checks below would pass on an empty graph: make sure edges are found."""
    assert f"{PACKAGE}.online.cycle" in GRAPH[f"{PACKAGE}.ros.predictor_node"]
    assert f"{PACKAGE}.data.history" in GRAPH[f"{PACKAGE}.affordance.dataset"]
    assert f"{PACKAGE}.training" in GRAPH[f"{PACKAGE}.motion.pipeline"]          # through the package
    assert _is_training(f"{PACKAGE}.motion.contact") and not _is_training(f"{PACKAGE}.motion.contact_model")


def test_the_runtime_imports_no_training_code():
    runtime = [m for m in MODULES if m.startswith((f"{PACKAGE}.online", f"{PACKAGE}.ros"))]
    assert len(runtime) >= 10
    bad = {m: sorted(n for n in reachable(m) if _is_training(n)) for m in runtime}
    assert not {m: v for m, v in bad.items() if v}, bad


def test_no_import_cycles():
    cycles = []
    for m in MODULES:
        # A module that can reach itself: find one module on the loop for the message.
        if m in reachable(m):
            back = [n for n in GRAPH[m] if m in reachable(n) or n == m]
            cycles.append((m, back))
    assert not cycles, cycles
