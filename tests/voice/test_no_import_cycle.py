"""brave_sim has no import circle (function-level imports count too), and never imports research."""
from pathlib import Path

from tests.helpers.import_graph import cycles, graph

ROOT = Path(__file__).resolve().parents[2] / "brave_sim"


def test_brave_sim_has_no_import_cycle():
    assert cycles(graph(ROOT, "brave_sim")) == []


def test_the_checker_finds_a_cycle(tmp_path):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("def f():\n    from pkg.b import g\n")
    (pkg / "b.py").write_text("from . import a\n")
    (pkg / "c.py").write_text("import pkg.a\n")
    assert cycles(graph(pkg, "pkg")) == [["pkg.a", "pkg.b"]]


def test_brave_sim_never_imports_research():
    """The research back-ends register themselves into the registry; the package never reaches for them."""
    import ast

    hits = []
    for path in ROOT.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) and not node.level else [])
            hits += [(path.name, n) for n in names if n == "research" or n.startswith("research.")]
    assert hits == []
