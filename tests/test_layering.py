"""The import graph: the SDK under its apps, apps off the backends, and no module importing itself round a cycle.

Every import counts, the ones inside functions too: a lazy import is a
dependency that waits for its moment.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
ROOTS = [REPO, *sorted((REPO / "backends").iterdir())]  # where top-level packages live
PACKAGES = ("romeo_sdk", "apps", "romeo_backend_pybullet", "romeo_backend_replay", "romeo_backend_naoqi_stub")


def _modules() -> dict[str, Path]:
    out = {}
    for root in ROOTS:
        for pkg in PACKAGES:
            base = root / pkg
            if not base.is_dir():
                continue
            for f in base.rglob("*.py"):
                parts = list(f.relative_to(root).with_suffix("").parts)
                if parts[-1] == "__init__":
                    parts = parts[:-1]
                out[".".join(parts)] = f
    return out


MODULES = _modules()


def _imports(name: str, path: Path) -> set[str]:
    """The project modules ``name`` imports."""
    is_pkg = path.name == "__init__.py"
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".") if is_pkg else name.split(".")[:-1]
                base = base[: len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            # ``from pkg import mod`` depends on the module; ``from mod import name`` on ``mod``
            targets = [f"{mod}.{a.name}" if f"{mod}.{a.name}" in MODULES else mod for a in node.names]
        else:
            continue
        for t in targets:
            while t and t not in MODULES:  # a name imported from a module: the module
                t = t.rpartition(".")[0]
            if t and t != name:
                out.add(t)
    return out


GRAPH = {name: _imports(name, path) for name, path in MODULES.items()}


def test_the_graph_covers_the_project():
    assert "romeo_sdk.robot" in GRAPH and "apps.door_opening.app" in GRAPH
    assert "romeo_backend_pybullet.backend" in GRAPH
    assert "romeo_sdk.robot" in GRAPH["romeo_sdk.registry"]
    assert "apps.door_opening.tools.stance" in GRAPH["apps.door_opening.tools.scene"]  # relative imports too


@pytest.mark.parametrize("layer,forbidden", [
    ("romeo_sdk", ("apps", "romeo_backend_")),  # the SDK knows neither its apps nor its backends
    ("apps", ("romeo_backend_",)),  # apps run on every backend, so they name none
])
def test_a_layer_never_imports_the_ones_above_it(layer, forbidden):
    bad = sorted(f"{m} imports {t}" for m, ts in GRAPH.items() if m.split(".")[0] == layer
                 for t in ts if t.startswith(forbidden))
    assert not bad, bad


def test_apps_never_import_a_robot_library():
    """What only a backend may use: an app that imports one runs on that backend alone."""
    banned = ("pybullet", "qi", "zenoh", "naoqi")
    bad = []
    for name, path in MODULES.items():
        if name.split(".")[0] != "apps":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            mods = [a.name for a in node.names] if isinstance(node, ast.Import) else (
                [node.module] if isinstance(node, ast.ImportFrom) and node.module and not node.level else [])
            bad += [f"{name} imports {m}" for m in mods if m.split(".")[0] in banned]
    assert not bad, bad


def _cycles() -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan, iteratively)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out = []
    counter = 0
    for start in sorted(GRAPH):
        if start in index:
            continue
        work = [(start, iter(sorted(GRAPH[start])))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on.add(start)
        while work:
            v, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(GRAPH.get(w, ())))))
                    break
                if w in on:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on.discard(w)
                        comp.append(w)
                        if w == v:
                            break
                    if len(comp) > 1:
                        out.append(sorted(comp))
    return out


def test_no_module_imports_itself_round_a_cycle():
    assert _cycles() == []


def test_the_cycle_finder_finds_a_cycle():
    GRAPH["romeo_sdk.errors"].add("romeo_sdk.robot")  # errors -> robot -> ... -> errors
    try:
        assert any("romeo_sdk.errors" in c for c in _cycles())
    finally:
        GRAPH["romeo_sdk.errors"].discard("romeo_sdk.robot")


def test_the_door_app_reads_in_small_pieces():
    """No file of the door app over 400 lines, no function over 60: each phase, skill and table on a screen or two."""
    long_files, long_functions = [], []
    for name, path in MODULES.items():
        if not name.startswith("apps.door_opening"):
            continue
        lines = path.read_text().splitlines()
        if len(lines) > 400:
            long_files.append(f"{name}: {len(lines)} lines")
        for node in ast.walk(ast.parse("\n".join(lines))):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) and node.end_lineno - node.lineno >= 60:
                long_functions.append(f"{name}.{node.name}: {node.end_lineno - node.lineno + 1} lines")
    assert not long_files and not long_functions, long_files + long_functions


def test_apps_change_controller_settings_only_in_a_scoped_block():
    """An app never assigns the controller's configuration in place: ``wbc.scoped(...)`` restores it on any exit."""
    writes = []
    for name, path in MODULES.items():
        if not name.startswith("apps."):
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            targets = node.targets if isinstance(node, ast.Assign) else (
                [node.target] if isinstance(node, ast.AugAssign | ast.AnnAssign) else [])
            for t in targets:
                for el in (t.elts if isinstance(t, ast.Tuple) else [t]):
                    if (isinstance(el, ast.Attribute) and isinstance(el.value, ast.Attribute)
                            and el.value.attr == "config"):
                        writes.append(f"{name}:{node.lineno} sets .config.{el.attr}")
    assert not writes, writes


def test_the_settings_check_sees_an_in_place_write(monkeypatch, tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("def f(loop):\n    speed, loop.wbc.config.return_speed = 1.0, 0.0\n")
    monkeypatch.setitem(MODULES, "apps.bad", bad)
    with pytest.raises(AssertionError, match=r"apps\.bad:2 sets \.config\.return_speed"):
        test_apps_change_controller_settings_only_in_a_scoped_block()
