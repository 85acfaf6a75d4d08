"""Dependencies run one way: no import cycle between the package's modules.

Every import counts, wherever it is: at the top of a module, under ``if TYPE_CHECKING:``
(a type is a dependency too) and inside functions (a lazy import, made for start-up time,
is still one). The one exception is a package's PEP 562 ``__getattr__``: a lazy attribute
of a package (``asyncmsn.load_batch``) is the package's API naming its own contents, not
code of the package using them.
"""

from __future__ import annotations

import ast
from pathlib import Path

import networkx as nx

PACKAGE = Path(__file__).resolve().parent.parent / "asyncmsn"


def module_names(root: Path) -> dict[str, Path]:
    names = {}
    for path in sorted(root.rglob("*.py")):
        parts = list(path.relative_to(root.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        names[".".join(parts)] = path
    return names


def lazy_attribute_hooks(tree: ast.Module, path: Path) -> set[ast.AST]:
    if path.name != "__init__.py":
        return set()
    return {
        node
        for node in tree.body
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) and node.name == "__getattr__"
    }


def imports_of(tree: ast.Module, skip: set[ast.AST]) -> list[ast.Import | ast.ImportFrom]:
    found, stack = [], [tree]
    while stack:
        node = stack.pop()
        if node in skip:
            continue
        if isinstance(node, ast.Import | ast.ImportFrom):
            found.append(node)
        stack.extend(ast.iter_child_nodes(node))
    return found


def targets(name: str, is_package: bool, node: ast.AST, names: dict[str, Path]) -> set[str]:
    """The package's modules ``node`` (in module ``name``) imports."""
    if isinstance(node, ast.Import):
        return {alias.name for alias in node.names if alias.name in names}
    base = node.module or ""
    if node.level:
        package = name.split(".") if is_package else name.split(".")[:-1]
        package = package[: len(package) - node.level + 1]
        base = ".".join([*package, *([node.module] if node.module else [])])
    found = set()
    for alias in node.names:
        submodule = f"{base}.{alias.name}"
        if submodule in names:
            found.add(submodule)  # from package import module
        elif base in names:
            found.add(base)
    return found


def import_graph(root: Path) -> nx.DiGraph:
    names = module_names(root)
    graph = nx.DiGraph()
    for name, path in names.items():
        graph.add_node(name)
        tree = ast.parse(path.read_text(), filename=str(path))
        is_package = path.name == "__init__.py"
        for node in imports_of(tree, lazy_attribute_hooks(tree, path)):
            for target in targets(name, is_package, node, names):
                if target != name:
                    graph.add_edge(name, target)
    return graph


def cycles(graph: nx.DiGraph) -> list[list[str]]:
    return [sorted(c) for c in nx.strongly_connected_components(graph) if len(c) > 1]


def test_the_package_has_no_import_cycle():
    graph = import_graph(PACKAGE)
    found = cycles(graph)
    loops = [[u for u, _ in nx.find_cycle(graph.subgraph(c))] for c in found]
    assert found == [], "import cycles: " + "; ".join(" -> ".join(loop) for loop in loops)
    # The graph is the real one, not an empty one.
    assert graph.number_of_nodes() > 80
    assert graph.has_edge("asyncmsn.simulation", "asyncmsn.radio.channel")
    assert graph.has_edge("asyncmsn.simulation", "asyncmsn.recording.writer")  # in a function
    assert graph.has_edge("asyncmsn.robot.beacons", "asyncmsn.robot.process")  # TYPE_CHECKING
    assert graph.has_edge("asyncmsn.robot.beacons", "asyncmsn.radio.calendar")  # from pkg import


def write(root: Path, files: dict[str, str]) -> Path:
    for relative, text in files.items():
        path = root / "pkg" / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return root / "pkg"


def test_cycles_through_types_functions_and_relative_imports_are_found(tmp_path):
    package = write(
        tmp_path,
        {
            "__init__.py": "def __getattr__(name):\n    from pkg.a import A\n    return A\n",
            "a.py": "import typing\nif typing.TYPE_CHECKING:\n    from pkg.sub import b\n",
            "sub/__init__.py": "",
            "sub/b.py": "def f():\n    from ..c import C\n",
            "c.py": "import pkg.a\nimport pkg\n",
            "d.py": "from pkg import c\n",
        },
    )
    graph = import_graph(package)
    assert cycles(graph) == [["pkg.a", "pkg.c", "pkg.sub.b"]]
    assert graph.has_edge("pkg.d", "pkg.c") and graph.has_edge("pkg.c", "pkg")
    assert not graph.has_edge("pkg", "pkg.a")  # the package's lazy attribute
