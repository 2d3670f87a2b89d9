"""Run the docstring examples of the public modules (doctest, ELLIPSIS | NORMALIZE_WHITESPACE)."""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = [
    "scoopjax",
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
