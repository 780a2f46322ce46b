"""The core imports no rclpy and no message packages (a pure core, a thin ROS layer), and
no module imports from a layer above its own (docs/architecture.md)."""

from __future__ import annotations

import ast
import pkgutil
import subprocess
import sys
from pathlib import Path

import pioneer_push_predictor

ROS_MODULES = (
    "rclpy",
    "std_msgs",
    "geometry_msgs",
    "sensor_msgs",
    "nav_msgs",
    "visualization_msgs",
    "pioneer_push_predictor_interfaces",
)
#: Where ROS may be imported.
ROS_EDGE = ("ros", "commands")
PACKAGE_DIR = Path(pioneer_push_predictor.__file__).resolve().parent

#: Bottom to top, as in docs/architecture.md: a module may import from its own layer and
#: the layers below it. A new top-level module or subpackage gets a row here.
LAYERS: tuple[frozenset[str], ...] = (
    frozenset({"__init__", "geometry", "rng", "robot", "camera", "config", "soak"}),
    frozenset({"features", "density", "sim", "reconstruction"}),
    frozenset({"learning", "bags"}),
    frozenset({"predictors", "experiments", "metrics"}),
    frozenset({"training"}),
    frozenset({"evaluation"}),
    frozenset({"push_request", "push_service"}),
    frozenset({"ros", "commands", "cli"}),
)


def _core_modules() -> list[str]:
    names = []
    for info in pkgutil.walk_packages(pioneer_push_predictor.__path__, "pioneer_push_predictor."):
        if info.name.startswith("pioneer_push_predictor.ros"):
            continue
        names.append(info.name)
    return names


def _imports(path: Path) -> list[tuple[int, str]]:
    """``(line, module)`` of every import in the file, at any depth (functions included);
    relative imports resolved against the package."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    package = ".".join(("pioneer_push_predictor", *path.relative_to(PACKAGE_DIR).parts[:-1]))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                module = f"{base}.{node.module}" if node.module else base
            else:
                module = node.module or ""
            out.append((node.lineno, module))
            if module == "pioneer_push_predictor":  # from pioneer_push_predictor import robot
                out += [(node.lineno, f"{module}.{alias.name}") for alias in node.names]
    return out


def _unit(path: Path) -> str:
    """The top-level module or subpackage a file belongs to (``learning``, ``cli``, …)."""
    first = path.relative_to(PACKAGE_DIR).parts[0]
    return first.removesuffix(".py")


def _sources() -> list[Path]:
    return sorted(PACKAGE_DIR.rglob("*.py"))


def test_core_imports_without_ros():
    modules = _core_modules()
    assert "pioneer_push_predictor.geometry.se3" in modules
    blocker = "; ".join(f"sys.modules[{m!r}] = None" for m in ROS_MODULES)
    imports = "; ".join(f"importlib.import_module({m!r})" for m in modules)
    code = f"import importlib, sys; {blocker}; {imports}"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr


def test_no_ros_import_outside_the_ros_edge_not_even_in_a_function():
    found = []
    for path in _sources():
        if _unit(path) in ROS_EDGE:
            continue
        for line, module in _imports(path):
            top = module.split(".")[0]
            if top in ROS_MODULES or top.endswith("_msgs"):
                found.append(f"{path.relative_to(PACKAGE_DIR)}:{line} imports {module}")
    assert not found, "ROS imports outside ros/ and commands/:\n" + "\n".join(found)


def test_the_ast_walk_sees_imports_inside_functions(tmp_path):
    # The check above must not be blind to what it looks for.
    probe = PACKAGE_DIR / "ros" / "processes.py"  # imports rclpy inside a function only
    assert any(m == "rclpy" and line > 100 for line, m in _imports(probe))
    nested = [m for line, m in _imports(PACKAGE_DIR / "commands" / "collect.py") if line > 30]
    assert "pioneer_push_predictor.experiments" in nested


def test_no_module_imports_from_a_layer_above_its_own():
    level = {unit: i for i, layer in enumerate(LAYERS) for unit in layer}
    units = {_unit(p) for p in _sources()}
    missing = sorted(units - set(level))
    assert not missing, f"modules without a layer (add them to LAYERS and the docs): {missing}"
    upward = []
    for path in _sources():
        mine = level[_unit(path)]
        for line, module in _imports(path):
            parts = module.split(".")
            if parts[0] != "pioneer_push_predictor" or len(parts) < 2:
                continue
            theirs = level.get(parts[1].removesuffix(".py"))
            if theirs is not None and theirs > mine:
                upward.append(f"{path.relative_to(PACKAGE_DIR)}:{line} imports {module}")
    assert not upward, "imports from a higher layer:\n" + "\n".join(upward)


def test_commands_are_thin():
    # A command parses its arguments and calls the library: a long module holds logic.
    lengths = {p.name: len(p.read_text(encoding="utf-8").splitlines())
               for p in (PACKAGE_DIR / "commands").glob("*.py")}  # fmt: skip
    assert lengths["collect.py"] > 50  # the glob finds the commands
    long = {name: n for name, n in lengths.items() if n > 200}
    assert not long, f"command modules over 200 lines: {long}"
