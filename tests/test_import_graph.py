"""brave_sim's import graph, read from the source with `ast`: no import circle, and no module
that only research/, tests/ or benchmarks/ use.

An edge A -> B is any import of B in A (module level or inside a function; `if TYPE_CHECKING:`
blocks excluded, they never run), a string constant naming a brave_sim module (what
`importlib.import_module` and the CLI's SUBCOMMAND_MODULES load), and `from P import NAME`
where the package P re-exports NAME lazily from a submodule through its `_EXPORTS` table.
Reachability starts at the `brave` entry point (brave_sim/cli.py); importing a module runs its
parent packages' `__init__` too, so those (and what they import) are reached with it.
"""
from __future__ import annotations

import ast
from pathlib import Path


REPO = Path(__file__).resolve().parents[1]
ENTRY = "brave_sim.cli"

#: Modules not reached from `brave`, each with why it must live in brave_sim all the same.
UNREACHED_OK: dict[str, str] = {}


def module_name(path: Path, root: Path = REPO) -> str:
    parts = path.relative_to(root).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules(root: Path = REPO) -> dict[str, Path]:
    """brave_sim's modules under the repository `root`: dotted name -> file."""
    return {module_name(p, root): p for p in sorted((root / "brave_sim").rglob("*.py"))}


def is_package(name: str, mods: dict[str, Path]) -> bool:
    return mods[name].name == "__init__.py"


def lazy_exports(tree: ast.Module) -> dict[str, str]:
    """A package __init__'s `_EXPORTS = {NAME: SUBMODULE}` table (empty if none)."""
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == "_EXPORTS"
                                                for t in node.targets):
            value = ast.literal_eval(node.value)
            return {k: v for k, v in value.items() if isinstance(v, str)}
    return {}


def _runtime_nodes(tree: ast.AST):
    """Every node, less the bodies of `if TYPE_CHECKING:`."""
    stack = [tree]
    while stack:
        node = stack.pop()
        yield node
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
                stack.extend(child.orelse)
                continue
            stack.append(child)


def import_graph(root: Path = REPO) -> dict[str, set[str]]:
    """Module -> the brave_sim modules it imports."""
    mods = modules(root)
    trees = {name: ast.parse(path.read_text(), str(path)) for name, path in mods.items()}
    exports = {name: lazy_exports(tree) for name, tree in trees.items() if is_package(name, mods)}
    graph: dict[str, set[str]] = {name: set() for name in mods}

    def target(module: str, name: str | None = None) -> str | None:
        if name is not None:
            if f"{module}.{name}" in mods:
                return f"{module}.{name}"
            sub = exports.get(module, {}).get(name)
            if sub and f"{module}.{sub}" in mods:
                return f"{module}.{sub}"
        return module if module in mods else None

    for name, tree in trees.items():
        package = name if is_package(name, mods) else name.rpartition(".")[0]
        for node in _runtime_nodes(tree):
            found: list[str | None] = []
            if isinstance(node, ast.Import):
                found = [target(a.name) for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    anchor = package.split(".")[:len(package.split(".")) - (node.level - 1)]
                    base = ".".join(anchor + ([base] if base else []))
                found = [target(base, a.name) for a in node.names]
            elif isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value in mods:
                found = [node.value]
            graph[name].update(t for t in found if t and t != name)
    return graph


def circles(graph: dict[str, set[str]]) -> list[set[str]]:
    """The groups of modules that import each other, directly or around (Tarjan's strongly
    connected components of more than one module)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                components.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return [set(c) for c in components]


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """One import path per circle, e.g. [a, b, c, a]: a imports b, b imports c, c imports a."""
    return [circle_through(graph, comp) for comp in circles(graph)]


def circle_through(graph: dict[str, set[str]], comp: set[str]) -> list[str]:
    """A circle inside one component, from its first module back to it (shortest, by BFS)."""
    start = min(comp)
    parent = {start: None}
    queue = [start]
    while queue:
        v = queue.pop(0)
        for w in sorted(graph[v] & comp):
            if w == start:
                path = [v]
                while parent[path[-1]] is not None:
                    path.append(parent[path[-1]])
                return [start] + path[::-1][1:] + [start] if len(path) > 1 else [start, v, start]
            if w not in parent:
                parent[w] = v
                queue.append(w)
    raise AssertionError(f"no circle in {sorted(comp)}")


def reached(graph: dict[str, set[str]], entry: str = ENTRY) -> set[str]:
    seen, todo = set(), [entry]
    while todo:
        v = todo.pop()
        if v in seen:
            continue
        seen.add(v)
        parents = [".".join(v.split(".")[:i]) for i in range(1, v.count(".") + 1)]
        todo.extend(p for p in parents if p in graph)
        todo.extend(graph[v])
    return seen


# ------------------------------------------------------------------ the checker itself
def _graph_of(tmp_path: Path, files: dict[str, str]) -> dict[str, set[str]]:
    for rel, text in files.items():
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text(text)
    return import_graph(tmp_path)


def test_the_checker_finds_a_circle_through_function_imports_and_lazy_exports(tmp_path):
    graph = _graph_of(tmp_path, {
        "brave_sim/__init__.py": "",
        "brave_sim/cli.py": "MODULES = ('brave_sim.a',)\n",
        "brave_sim/a.py": "def f():\n    from brave_sim.p import thing\n",
        "brave_sim/p/__init__.py": "_EXPORTS = {'thing': 'b'}\n",
        "brave_sim/p/b.py": "from . import c\n",
        "brave_sim/p/c.py": "import brave_sim.a\nfrom typing import TYPE_CHECKING\n"
                            "if TYPE_CHECKING:\n    from brave_sim import lonely\n",
        "brave_sim/lonely.py": "",
    })
    assert graph["brave_sim.a"] == {"brave_sim.p.b"} and graph["brave_sim.p.b"] == {"brave_sim.p.c"}
    assert cycles(graph) == [["brave_sim.a", "brave_sim.p.b", "brave_sim.p.c", "brave_sim.a"]]
    assert reached(graph) == {"brave_sim", "brave_sim.cli", "brave_sim.a", "brave_sim.p",
                              "brave_sim.p.b", "brave_sim.p.c"}   # lonely: only a type hint


# ------------------------------------------------------------------ brave_sim itself
def test_no_import_circle_in_brave_sim():
    graph = import_graph()
    found = circles(graph)
    assert not found, "import circles:\n" + "\n".join(
        f"{' -> '.join(circle_through(graph, c))} (the circle's {len(c)} modules: {', '.join(sorted(c))})"
        for c in found)


def test_every_module_is_reached_from_the_brave_command():
    graph = import_graph()
    seen = reached(graph)
    mods = modules()
    alone = sorted(m for m in graph if m not in seen and not is_package(m, mods)
                   and m not in UNREACHED_OK)
    assert not alone, ("modules the `brave` command never imports (only research/, tests/ or "
                       "benchmarks/ use them):\n" + "\n".join(alone))
    stale = sorted(m for m in UNREACHED_OK if m not in mods or m in seen)
    assert not stale, f"UNREACHED_OK names modules that are gone or reached now: {stale}"
