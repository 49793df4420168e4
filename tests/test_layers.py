"""The house's rules, read from the code's own imports (with `ast`, every import anywhere in
a module: at the top, inside a function, under TYPE_CHECKING):

- each package imports only the packages before it in `LAYERS` (or itself): the data flow
  of docs/architecture.md, written down here once;
- no module imports a module that imports it back, directly or around a loop;
- no module takes a private name (`_x`) from another module;
- only the CLI builds a virtual cell (`robline.sim`): planning and calibration never see
  the truth (tests/sim/test_sim_boundary.py says what the CLI may take from it).
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "robline"

#: the packages of robline, lowest first; a layer may import the layers before it and
#: itself, never a later one nor (for a layer of several) its siblings
LAYERS: tuple[tuple[str, ...], ...] = (
    ("robline.errors", "robline.tolerances"),
    ("robline.geometry", "robline.schemas"),
    ("robline.cell", "robline.sensors"),
    ("robline.robot",),
    ("robline.compensation", "robline.task"),
    ("robline.plan", "robline.trajectory"),
    ("robline.control",),
    ("robline.calibration", "robline.sim"),
    ("robline.job",),
    ("robline.export", "robline.plots", "robline.predict", "robline.view"),
    ("robline.cli",),
)
#: modules at the top of the package that belong to no layer
TOP = {"robline"}


def _module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


MODULES = _modules()


def _imports(name: str, path: Path) -> Iterator[tuple[str, set[str], int]]:
    """(imported robline module, the names taken from it, line) of every import."""
    tree = ast.parse(path.read_text(), str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("robline"):
                    yield a.name, set(), node.lineno
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            if not module.startswith("robline"):
                continue
            plain = set()
            for a in node.names:
                sub = f"{module}.{a.name}"
                if sub in MODULES:  # `from robline.cli import run`: the submodule
                    yield sub, set(), node.lineno
                else:
                    plain.add(a.name)
            if plain:
                yield module, plain, node.lineno


def _graph() -> dict[str, dict[str, int]]:
    """module -> {imported module: first line}."""
    graph: dict[str, dict[str, int]] = {}
    for name, path in MODULES.items():
        edges = graph.setdefault(name, {})
        for module, _names, line in _imports(name, path):
            if module != name:
                edges.setdefault(module, line)
    return graph


def _layer(module: str) -> tuple[int, str] | None:
    for i, layer in enumerate(LAYERS):
        for pkg in layer:
            if module == pkg or module.startswith(pkg + "."):
                return i, pkg
    return None


def test_every_module_has_a_layer() -> None:
    lost = [m for m in MODULES if m not in TOP and _layer(m) is None]
    assert not lost, f"modules in no layer of LAYERS: {lost}"


def test_imports_follow_the_layers() -> None:
    against = []
    for name, edges in _graph().items():
        mine = _layer(name)
        if mine is None:
            continue
        for module, line in edges.items():
            theirs = _layer(module)
            if theirs is None:
                continue
            if theirs[0] > mine[0] or (theirs[0] == mine[0] and theirs[1] != mine[1]):
                against.append(
                    f"{MODULES[name].relative_to(ROOT)}:{line}: {name} ({mine[1]}) "
                    f"imports {module} ({theirs[1]})"
                )
    assert not against, "imports against the package order:\n" + "\n".join(against)


def _cycles(graph: dict[str, dict[str, int]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, {}):
            if w not in graph:
                continue
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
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

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_no_import_loops() -> None:
    graph = _graph()
    loops = _cycles(graph)
    lines = []
    for comp in loops:
        inside = set(comp)
        arrows = [
            f"    {a} -> {b} (line {graph[a][b]})" for a in comp for b in graph[a] if b in inside
        ]
        lines.append(f"a loop of {len(comp)} modules:\n" + "\n".join(arrows))
    assert not loops, "\n".join(lines)


def _private(name: str) -> bool:
    """`_x`, not a dunder such as `__version__` (public by convention)."""
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def test_no_private_name_crosses_a_module() -> None:
    crossing = [
        f"{MODULES[name].relative_to(ROOT)}:{line}: takes "
        f"{sorted(n for n in names if _private(n))} from {module}"
        for name, path in MODULES.items()
        for module, names, line in _imports(name, path)
        if module != name and any(_private(n) for n in names)
    ]
    assert not crossing, "\n".join(crossing)


def test_only_the_cli_builds_a_virtual_cell() -> None:
    users = sorted(
        {
            name
            for name, edges in _graph().items()
            for module in edges
            if (module == "robline.sim" or module.startswith("robline.sim."))
            and not (name == "robline.sim" or name.startswith("robline.sim."))
            and not name.startswith("robline.cli")
        }
    )
    assert not users, f"modules outside the CLI that import the virtual cell: {users}"


def test_the_checks_see_the_whole_package() -> None:
    graph = _graph()
    assert "robline.calibration.registry" in graph
    assert "robline.calibration.tcf.camera_stage" in graph["robline.calibration.registry"]  # lazy
    assert len(MODULES) > 100
    assert _cycles({"a": {"b": 1}, "b": {"c": 1}, "c": {"a": 1}, "d": {"a": 1}}) == [
        ["a", "b", "c"]
    ]
