"""The package's layout: imports run one way, along the pipeline, with no cycles.

Every ``import`` statement of ``src/maxload`` is read (module level, inside
functions and under ``TYPE_CHECKING`` alike: a function-level import is still a
dependency), and each module is placed on its layer of the data flow.  A module
may import only from its own layer's package or a lower layer, and the import
graph between modules has no cycle.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "maxload"

#: Layers of the pipeline, lowest first: a module imports only from its layer or below.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("errors", "_version"),
    ("_files", "_checks"),
    ("model",),
    ("base_motion",),
    ("dynamics",),
    ("task", "tasks", "boundary", "task_robot", "task_limits", "task_settings"),
    ("trajectory",),
    ("indirect",),
    ("direct",),
    ("verification", "replay"),
    ("search",),
    ("results",),
    ("show",),
    ("study",),
    ("cli",),
)

#: Largest module [lines]: a module that grows past this holds two concepts.
MAX_LINES = 600


def _module_name(path: Path) -> str:
    parts = path.relative_to(SRC.parent).with_suffix("").parts
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in sorted(SRC.rglob("*.py"))}


def _imports(path: Path, name: str) -> set[str]:
    """Names of maxload modules imported anywhere in the file."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out: set[str] = set()
    modules = _modules()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.split(".")[0] == "maxload")
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                mod = ".".join([*base, node.module] if node.module else base)
            else:
                mod = node.module or ""
            if mod.split(".")[0] != "maxload":
                continue
            out.add(mod)
            for a in node.names:  # ``from maxload.x import y`` where y is a module
                if f"{mod}.{a.name}" in modules:
                    out.add(f"{mod}.{a.name}")
    out.discard(name)
    return out


def _layer(module: str) -> int | None:
    parts = module.split(".")
    if len(parts) < 2:
        return None  # the package itself: the public API, above everything
    for i, names in enumerate(LAYERS):
        if parts[1] in names:
            return i
    return None


def _graph() -> dict[str, set[str]]:
    return {name: _imports(path, name) for name, path in _modules().items()}


def test_every_module_has_a_layer():
    missing = [m for m in _modules() if m != "maxload" and _layer(m) is None]
    assert not missing, f"modules outside the layers {LAYERS}: {missing}"


def test_imports_run_down_the_pipeline():
    upward = []
    for name, deps in _graph().items():
        mine = _layer(name)
        if mine is None:
            continue
        for dep in deps:
            theirs = _layer(dep)
            if theirs is None:
                upward.append(f"{name} imports the top-level package {dep}")
            elif theirs > mine:
                upward.append(f"{name} (layer {mine}) imports {dep} (layer {theirs})")
    assert not upward, "\n".join(sorted(upward))


def test_no_import_cycles():
    graph = _graph()
    modules = set(graph)

    def resolve(dep: str) -> str | None:
        while dep and dep not in modules:
            dep = dep.rpartition(".")[0]
        return dep or None

    edges = {
        name: {r for d in deps if (r := resolve(d)) is not None and r != name}
        for name, deps in graph.items()
    }
    # a package's __init__ re-exports its modules: its arrows into its own
    # modules are not dependencies of those modules on it
    for name in edges:
        edges[name] = {d for d in edges[name] if not d.startswith(name + ".")}
    state: dict[str, int] = {}
    cycles: list[list[str]] = []

    def visit(node: str, stack: list[str]) -> None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(edges[node]):
            if state.get(nxt) == 1:
                cycles.append([*stack[stack.index(nxt) :], nxt])
            elif nxt not in state:
                visit(nxt, stack)
        stack.pop()
        state[node] = 2

    for node in sorted(edges):
        if node not in state:
            visit(node, [])
    assert not cycles, "\n".join(" -> ".join(c) for c in cycles)


@pytest.mark.parametrize("name", sorted(_modules()))
def test_module_size(name):
    lines = len(_modules()[name].read_text(encoding="utf-8").splitlines())
    assert lines <= MAX_LINES, f"{name}: {lines} lines (at most {MAX_LINES})"


def test_the_walker_sees_function_level_imports(tmp_path):
    """The check is not blind to imports hidden inside functions."""
    path = SRC / "verification.py"
    text = "def f():\n    from maxload.cli import main\n"
    fake = tmp_path / "verification.py"
    fake.write_text(text)
    assert "maxload.cli" in _imports(fake, "maxload.verification")
    assert path.exists()


def test_public_api_and_typing_marker():
    import maxload

    for name in ("max_payload_direct", "load_result", "SavedResult", "Trajectory", "verify_direct"):
        assert name in maxload.__all__ and hasattr(maxload, name), name
    assert (SRC / "py.typed").is_file()
