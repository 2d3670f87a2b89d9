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


def test_the_scan_catches_each_kind(tmp_path):
    """The scan itself, on a small made-up package (independent of the real tree)."""
    pkg = tmp_path / "scoopjax"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "sub" / "a.py").write_text("def _helper(): pass\ndef public(): return _helper()\n")
    (pkg / "sub" / "_hidden.py").write_text("x = 1\n")
    (pkg / "b.py").write_text(
        "from scoopjax.sub.a import _helper, public\n"
        "from .sub import a as mod_a\n"
        "from scoopjax.sub._hidden import x\n"
        "import scoopjax.sub.a\n"
        "y = mod_a._helper\n"
        "from scoopjax.sub.a import __doc__\n"  # dunder: fine
        "import numpy as np\nz = np._pytesttester\n"  # third party: out of scope
    )
    found = {what for _, what in cross_module_private_uses(pkg)}
    assert found == {"from scoopjax.sub.a import _helper", "from scoopjax.sub._hidden import ...",
                     "mod_a._helper"}
