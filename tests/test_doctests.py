"""Run the docstring examples of the public modules (doctest, ELLIPSIS | NORMALIZE_WHITESPACE)."""

from __future__ import annotations

import doctest
import importlib
import inspect

import pytest

MODULES = [
    "scoopjax",
    "scoopjax.types",
    "scoopjax.geometry",
    "scoopjax.hand",
    "scoopjax.cloud",
    "scoopjax.contact",
    "scoopjax.quality",
    "scoopjax.objective",
    "scoopjax.search",
    "scoopjax.planner",
    "scoopjax.config",
    "scoopjax.objects",
    "scoopjax.scene",
    "scoopjax.segment",
    "scoopjax.viz",
    "scoopjax.io",
    "scoopjax.sim.mjcf",
    "scoopjax.sim.scene",
    "scoopjax.sim.controller",
    "scoopjax.sim.rollout",
    "scoopjax.sim.render",
]
OPTIONAL = ["scoopjax.refine", "scoopjax.robust", "scoopjax.surrogate"]
"""Modules tested when present (skipped, not failed, where this checkout lacks them)."""
FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE


def _import(name):
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as e:
        if name in OPTIONAL and e.name == name:
            pytest.skip(f"{name} is not in this checkout")
        raise


@pytest.mark.parametrize("name", MODULES + OPTIONAL)
def test_doctests(name):
    module = _import(name)
    result = doctest.testmod(module, optionflags=FLAGS, verbose=False, report=True)
    assert result.failed == 0, f"{result.failed} of {result.attempted} doctest examples failed in {name}"


def test_some_examples_ran():
    """At least one example ran overall (guards against docstrings silently losing their examples)."""
    finder, total = doctest.DocTestFinder(), 0
    for name in MODULES:
        total += sum(len(t.examples) for t in finder.find(importlib.import_module(name)))
    assert total > 0


FULLY_DOCUMENTED = [
    "scoopjax",
    "scoopjax.types",
    "scoopjax.geometry",
    "scoopjax.hand",
    "scoopjax.config",
    "scoopjax.cloud",
    "scoopjax.io",
    "scoopjax.viz",
    "scoopjax.surrogate",
    "scoopjax.refine",
    "scoopjax.robust",
]
"""Modules whose every public function, class and method has a doctest example (add yours here)."""


def _public_names(module):
    """Qualified names of the public functions/classes defined in ``module`` and their methods."""
    names = []
    for name, obj in vars(module).items():
        if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__:
            continue  # private, or imported from elsewhere
        if not (inspect.isclass(obj) or inspect.isroutine(inspect.unwrap(obj))):
            continue  # constants, type aliases
        names.append(name)
        if inspect.isclass(obj):
            for attr, member in vars(obj).items():
                if attr.startswith("_"):
                    continue
                if isinstance(member, (staticmethod, classmethod)):
                    member = member.__func__
                if isinstance(member, property) or inspect.isroutine(member):
                    names.append(f"{name}.{attr}")
    return names


@pytest.mark.parametrize("name", FULLY_DOCUMENTED)
def test_every_public_name_has_an_example(name):
    """Every public name of a fully documented module has a ``>>>`` example that doctest runs."""
    assert name in MODULES + OPTIONAL, f"{name}'s examples are not run by test_doctests"
    module = _import(name)
    found = {t.name for t in doctest.DocTestFinder().find(module) if t.examples}
    missing = [
        q for q in _public_names(module) if f"{module.__name__}.{q}" not in found
    ]
    assert not missing, f"{name}: no doctest example in the docstring of {missing}"
