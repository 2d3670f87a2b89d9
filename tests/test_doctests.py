"""Run the docstring examples of the public modules (doctest, ELLIPSIS | NORMALIZE_WHITESPACE)."""

from __future__ import annotations

import doctest
import importlib
import inspect

import pytest

MODULES = [
    "scoopjax",
    "scoopjax.types",
    "scoopjax.model",
    "scoopjax.planning",
    "scoopjax.perception",
    "scoopjax.data",
    "scoopjax.model.geometry",
    "scoopjax.model.hand",
    "scoopjax.model.cloud",
    "scoopjax.model.contact",
    "scoopjax.model.distances",
    "scoopjax.model.quality",
    "scoopjax.model.objective",
    "scoopjax.planning.search",
    "scoopjax.planning.paper_ga",
    "scoopjax.planning.planner",
    "scoopjax.model.problem",
    "scoopjax.model.results",
    "scoopjax.planning.core",
    "scoopjax.model.config",
    "scoopjax.data.objects",
    "scoopjax.data.synthetic",
    "scoopjax.perception.types",
    "scoopjax.perception.planes",
    "scoopjax.perception.cluster",
    "scoopjax.perception.plane_evidence",
    "scoopjax.perception.segment",
    "scoopjax.perception.sensors",
    "scoopjax.perception.noise",
    "scoopjax.perception.plausibility",
    "scoopjax.viz",
    "scoopjax.io",
    "scoopjax.threads",
    "scoopjax.cli",
    "scoopjax.planning.parallel",
    "scoopjax.workflows.pipeline",
    "scoopjax.workflows.dataset",
    "scoopjax.sim",
    "scoopjax.sim.mjcf",
    "scoopjax.sim.scene",
    "scoopjax.sim.controller",
    "scoopjax.sim.rollout",
    "scoopjax.sim.success",
    "scoopjax.sim.render",
    "scoopjax.sim.mjx_collision",
    "scoopjax.sim.mesh",
    "scoopjax.sim.cloud_model",
    "scoopjax.workflows.verify",
    "scoopjax.cache",
    "scoopjax.workflows.trajectory",
    "scoopjax.cli.viewer",
    "scoopjax.workflows.design",
]
OPTIONAL = ["scoopjax.planning.refine", "scoopjax.planning.robust", "scoopjax.model.surrogate"]
"""Modules tested when present (skipped, not failed, where this checkout lacks them)."""
FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE


def _import(name):
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as e:
        if name in OPTIONAL and e.name == name:
            pytest.skip(f"{name} is not in this checkout")
        raise


SLOW_SUFFIXES = (".robust", ".surrogate", ".refine")
"""Modules whose examples plan end to end several times (2–2.5 min each on the 2-core CI machine):
run in CI's slow pass; their behaviour has its own tests (test_robust, test_refine, test_surrogate)."""


def _params(names):
    return [pytest.param(n, marks=pytest.mark.slow) if n.endswith(SLOW_SUFFIXES) else n for n in names]


@pytest.mark.parametrize("name", _params(MODULES + OPTIONAL))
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


FULLY_DOCUMENTED = MODULES + OPTIONAL
"""Modules whose every public function, class and method has a doctest example: all of them."""


def test_every_module_is_listed():
    """A new module under scoopjax/ cannot skip the doctest run by being left off MODULES."""
    import pkgutil

    import scoopjax

    found = {"scoopjax"} | {m.name for m in pkgutil.walk_packages(scoopjax.__path__, "scoopjax.")}
    found -= {"scoopjax.models"}  # data (MJCF files), no code
    assert found <= set(MODULES + OPTIONAL), sorted(found - set(MODULES + OPTIONAL))


def _public_names(module):
    """Qualified names of the public functions/classes defined in ``module`` and their methods.

    Methods a library generates elsewhere (``flax.struct.dataclass``'s ``replace``) are left out:
    their docstrings are not the module's to write, and doctest does not look at them.
    """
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
                    code = inspect.unwrap(member.fget if isinstance(member, property) else member)
                    if getattr(code, "__module__", module.__name__) != module.__name__:
                        continue  # generated by another library (e.g. flax.struct's replace)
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
