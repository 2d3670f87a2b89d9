"""scoopjax: grasp planning for the Soft ScoopGripper in JAX, with MuJoCo/MJX execution.

Public API (everything else is internal; the functions live in :mod:`scoopjax.api`, the front door):

* :class:`Problem` (a cloud, its sliding plane and obstacles, prepared once) →
  :func:`plan`, :func:`plan_batch` → :class:`Plan`; :class:`Bounds`, :class:`SearchConfig`
  (the search, the GA's own hyper-parameters included)
* ``plan(..., verify=VerifyConfig(...))`` → :class:`VerifiedPlan`: sim-verified planning
  (``scoopjax.workflows.verify``; with ``verify`` None, :func:`plan` is the planner's own call)
* :func:`evaluate` → :class:`EvalResult`
* :class:`HandParams` (the SSG's dimensions), :class:`ModelConfig` (static model settings)
* modules: ``scoopjax.model.quality`` (grasp matrix, GII), ``scoopjax.data.objects`` (the paper's objects),
  ``scoopjax.data.synthetic`` (clouds, RGB-D scenes), ``scoopjax.perception.segment`` (planes, object cluster),
  ``scoopjax.sim`` (MuJoCo/MJX execution), ``scoopjax.viz`` (pictures)

Importing scoopjax is cheap: it imports neither JAX nor any submodule. Each name above is imported
on first use (module ``__getattr__``), so a command can refuse a bad input before JAX loads, and
``jax_num_cpu_devices`` (or ``scoopjax.planning.parallel.use_all_cpu_cores``) can still be set
after ``import scoopjax`` (``tests/test_problem.py`` checks both).

Example (the names above are re-exported here; see :func:`plan` for a planning run):
  >>> import scoopjax
  >>> scoopjax.HandParams().scoop_length, scoopjax.ModelConfig().n_points
  (0.16, 1024)
  >>> all(hasattr(scoopjax, n) for n in scoopjax.__all__), "plan" in scoopjax.__all__
  (True, True)
"""

from __future__ import annotations

import importlib as _importlib

__version__ = "0.1.0"

_HOMES = {
    "Bounds": "scoopjax.model.results",
    "EvalResult": "scoopjax.model.results",
    "HandParams": "scoopjax.model.hand",
    "ModelConfig": "scoopjax.model.config",
    "Plan": "scoopjax.model.results",
    "Problem": "scoopjax.model.problem",
    "SearchConfig": "scoopjax.planning.search",
    "VerifiedPlan": "scoopjax.workflows.verify",
    "VerifyConfig": "scoopjax.workflows.verify",
    "evaluate": "scoopjax.api",
    "plan": "scoopjax.api",
    "plan_batch": "scoopjax.api",
}
"""Each public name and the module it is imported from on first use."""

__all__ = sorted([*_HOMES, "__version__"])


def __getattr__(name: str) -> object:
    """A public name, imported from its module on first use (then kept here: one import each).

    Example:
      >>> import scoopjax
      >>> scoopjax.__getattr__("Bounds").__name__
      'Bounds'
    """
    home = _HOMES.get(name)
    if home is None:
        raise AttributeError(f"module 'scoopjax' has no attribute {name!r}")
    value = getattr(_importlib.import_module(home), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    """The module's names, the public ones not yet imported included.

    Example:
      >>> import scoopjax
      >>> "plan" in dir(scoopjax)
      True
    """
    return sorted(set(globals()) | set(__all__))
