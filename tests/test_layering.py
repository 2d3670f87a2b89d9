"""The package's modules use each other only through public names (issue 16).

A private name (``_name``) is a module's own business: importing it into another module, or
reaching it as ``module._name``, couples the two modules' internals, and a change of one then
breaks the other silently. These tests walk the syntax tree of every module under ``scoopjax/``
(no import, so they are fast and see modules whose dependencies are missing) and fail on such a
use across modules of the package. Third-party private names (``mujoco.mjx._src``) are outside
their scope.
"""

from __future__ import annotations

import ast
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[1] / "scoopjax"

KNOWN: set[tuple[str, str]] = set()
"""Private attribute uses that predate this test, in files whose owners have yet to fix them:
give the name a public one (or keep it home), then delete the entry. Never add one."""


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _module_name(path: pathlib.Path, root: pathlib.Path) -> str:
    rel = path.relative_to(root.parent).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(parts)


def _absolute(node: ast.ImportFrom, module: str, is_package: bool) -> str:
    """The absolute module an ``ImportFrom`` names (relative imports resolved)."""
    if not node.level:
        return node.module or ""
    base = module.split(".")
    base = base if is_package else base[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def cross_module_private_uses(root: pathlib.Path = ROOT) -> list[tuple[str, str]]:
    """``(file, what)`` for every private name of a scoopjax module used by another module.

    Caught: ``from scoopjax.a import _x``, ``import scoopjax.a._b`` / ``from scoopjax.a import
    _b`` (a private module), and ``a._x`` where ``a`` is bound to a scoopjax module by an
    import in that file.
    """
    found = []
    for path in sorted(root.rglob("*.py")):
        module = _module_name(path, root)
        rel = path.relative_to(root.parent).as_posix()
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=rel)
        aliases: dict[str, str] = {}  # local name → scoopjax module it is bound to
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                src = _absolute(node, module, path.name == "__init__.py")
                if src.split(".")[0] != "scoopjax":
                    continue
                if any(_private(p) for p in src.split(".")):
                    found.append((rel, f"from {src} import ..."))
                for a in node.names:
                    if _private(a.name) and src != module:
                        found.append((rel, f"from {src} import {a.name}"))
                    aliases[a.asname or a.name] = f"{src}.{a.name}"
            elif isinstance(node, ast.Import):
                for a in node.names:
                    if a.name.split(".")[0] != "scoopjax":
                        continue
                    if any(_private(p) for p in a.name.split(".")):
                        found.append((rel, f"import {a.name}"))
                    aliases[a.asname or a.name.split(".")[0]] = a.name if a.asname else "scoopjax"
        for node in ast.walk(tree):
            if (isinstance(node, ast.Attribute) and _private(node.attr) and isinstance(node.value, ast.Name)
                    and node.value.id in aliases and aliases[node.value.id] != module):
                found.append((rel, f"{node.value.id}.{node.attr}"))
    return sorted(set(found))


def test_no_private_name_crosses_a_module_boundary():
    new = [u for u in cross_module_private_uses() if u not in KNOWN]
    assert not new, f"private names used across scoopjax modules (make them public or keep them home): {new}"


def _package(tmp_path: pathlib.Path, files: dict[str, str]) -> pathlib.Path:
    """A made-up package ``scoopjax`` under ``tmp_path`` with these files (path → source)."""
    pkg = tmp_path / "scoopjax"
    for rel, text in {"__init__.py": "", **files}.items():
        (pkg / rel).parent.mkdir(parents=True, exist_ok=True)
        (pkg / rel).write_text(text)
    return pkg


def test_the_scan_catches_each_kind(tmp_path):
    """The scan itself, on a small made-up package (independent of the real tree)."""
    pkg = _package(tmp_path, {
        "sub/__init__.py": "",
        "sub/a.py": "def _helper(): pass\ndef public(): return _helper()\n",
        "sub/_hidden.py": "x = 1\n",
        "b.py": (
            "from scoopjax.sub.a import _helper, public\n"
            "from .sub import a as mod_a\n"
            "from scoopjax.sub._hidden import x\n"
            "import scoopjax.sub.a\n"
            "y = mod_a._helper\n"
            "from scoopjax.sub.a import __doc__\n"  # dunder: fine
            "import numpy as np\nz = np._pytesttester\n"  # third party: out of scope
        ),
    })
    found = {what for _, what in cross_module_private_uses(pkg)}
    assert found == {"from scoopjax.sub.a import _helper", "from scoopjax.sub._hidden import ...",
                     "mod_a._helper"}


# --- import direction (issue 29): the static import graph, imports inside functions included ---

FOUNDATION = {"scoopjax.types", "scoopjax.io", "scoopjax.lzf", "scoopjax.cache", "scoopjax.threads", "scoopjax.spatial"}
"""Top-level modules every layer may use (no JAX model, no simulator, no host workflow)."""

ALLOWED: dict[str, set[str]] = {
    "foundation": {"foundation"},
    "model": {"model", "types", "spatial"},  # the traced hand model: nothing else
    "planning": {"model", "planning", "foundation"},
    "perception": {"perception", "model", "foundation"},
    "data": {"data", "model", "foundation"},
    "sim": {"sim", "model", "data", "foundation"},
    "viz": {"viz", "model", "perception", "data", "sim", "foundation"},
    "api": {"api", "model", "planning", "perception", "workflows", "foundation"},
    "workflows": {"workflows", "api", "model", "planning", "perception", "data", "sim", "viz", "foundation"},
    "cli": {"cli", "api", "workflows", "model", "planning", "perception", "data", "sim", "viz", "foundation"},
}
"""Layer → the layers it may import. ``api`` is ``scoopjax`` itself and ``scoopjax.api``."""


def layer(module: str) -> str:
    """The layer of a scoopjax module (``scoopjax.sim.rollout`` → ``sim``)."""
    if module in ("scoopjax", "scoopjax.api"):
        return "api"
    if module in FOUNDATION:
        return "foundation"
    return module.split(".")[1]


def _allowed(src: str, dst: str) -> bool:
    a, b = layer(src), layer(dst)
    if b in ALLOWED[a]:
        return True
    return a == "model" and dst in {"scoopjax.types", "scoopjax.spatial"}


def import_graph(root: pathlib.Path = ROOT) -> dict[str, set[str]]:
    """Module → the scoopjax modules it imports anywhere in its file (top level or in functions).

    ``from scoopjax.a import b`` counts as importing ``scoopjax.a.b`` when that is a module, else
    ``scoopjax.a``; a package's ``__init__`` is the package's own module.
    """
    paths = {_module_name(p, root): p for p in sorted(root.rglob("*.py"))}

    def resolve(name: str) -> str:
        while name and name not in paths:
            name = name.rpartition(".")[0]
        return name

    graph: dict[str, set[str]] = {}
    for module, path in paths.items():
        edges: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                edges |= {resolve(a.name) for a in node.names if a.name.split(".")[0] == root.name}
            elif isinstance(node, ast.ImportFrom):
                src = _absolute(node, module, path.name == "__init__.py")
                if src.split(".")[0] != root.name:
                    continue
                edges |= {resolve(f"{src}.{a.name}") if f"{src}.{a.name}" in paths else resolve(src)
                          for a in node.names}
        graph[module] = edges - {module, ""}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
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


def test_imports_point_one_way():
    bad = sorted(f"{a} imports {b}" for a, bs in import_graph().items() for b in bs if not _allowed(a, b))
    assert not bad, "imports against the layering (CONTRIBUTING.md, Layout):\n" + "\n".join(bad)


def test_no_import_cycle():
    found = cycles(import_graph())
    assert not found, f"import cycles (imports inside functions count): {found}"


def test_the_graph_sees_function_level_imports(tmp_path):
    """The graph and the cycle finder on a made-up package: a cycle hidden in a function is found."""
    pkg = _package(tmp_path, {
        "model/__init__.py": "",
        "model/a.py": "def f():\n    from scoopjax.cli import main\n",
        "cli.py": "from scoopjax.model import a\nmain = 1\n",
        "types.py": "import numpy\n",
    })
    g = import_graph(pkg)
    assert g["scoopjax.model.a"] == {"scoopjax.cli"} and g["scoopjax.cli"] == {"scoopjax.model.a"}
    assert cycles(g) == [["scoopjax.cli", "scoopjax.model.a"]]
    assert not _allowed("scoopjax.model.a", "scoopjax.cli") and _allowed("scoopjax.cli", "scoopjax.model.a")
    assert _allowed("scoopjax.model.a", "scoopjax.types") and not _allowed("scoopjax.model.a", "scoopjax.io")


def test_every_package_is_installed():
    """Each folder of scoopjax/ with an __init__.py is in pyproject's package list (else a
    non-editable install, the one CI makes, would lack it)."""
    import tomllib

    pyproject = tomllib.loads((ROOT.parent / "pyproject.toml").read_text(encoding="utf-8"))
    listed = set(pyproject["tool"]["setuptools"]["packages"])
    found = {_module_name(p, ROOT) for p in ROOT.rglob("__init__.py")}
    assert found <= listed, f"add to [tool.setuptools] packages in pyproject.toml: {sorted(found - listed)}"
