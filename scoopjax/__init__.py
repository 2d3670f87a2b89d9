"""scoopjax: grasp planning for the Soft ScoopGripper in JAX, with MuJoCo/MJX execution.

Public API (everything else is internal):

* :func:`plan`, :func:`plan_batch` → :class:`Plan`; :class:`Bounds`, :class:`SearchConfig`
* :func:`evaluate` → :class:`EvalResult`
* :class:`HandParams` (the SSG's dimensions), :class:`ModelConfig` (static model settings)
* modules: ``scoopjax.quality`` (grasp matrix, GII), ``scoopjax.objects`` (the paper's objects),
  ``scoopjax.scene`` (clouds, RGB-D scenes), ``scoopjax.segment`` (planes, object cluster),
  ``scoopjax.sim`` (MuJoCo/MJX execution), ``scoopjax.viz`` (pictures)

Example (the names above are re-exported here; see :func:`plan` for a planning run):
  >>> import scoopjax
  >>> scoopjax.HandParams().scoop_length, scoopjax.ModelConfig().n_points
  (0.16, 1024)
  >>> all(hasattr(scoopjax, n) for n in scoopjax.__all__), "plan" in scoopjax.__all__
  (True, True)
"""

import importlib
from typing import TYPE_CHECKING

from scoopjax.config import ModelConfig
from scoopjax.hand import HandParams

if TYPE_CHECKING:  # for type checkers and IDEs; at run time these load on first use
    from scoopjax.planner import Bounds, EvalResult, Plan, evaluate, plan, plan_batch
    from scoopjax.search import SearchConfig

__version__ = "0.1.0"

_LAZY = {
    "Bounds": "scoopjax.planner",
    "EvalResult": "scoopjax.planner",
    "Plan": "scoopjax.planner",
    "evaluate": "scoopjax.planner",
    "plan": "scoopjax.planner",
    "plan_batch": "scoopjax.planner",
    "SearchConfig": "scoopjax.search",
}
"""Names imported on first use, so that ``import scoopjax`` starts no JAX backend (evosax starts
one when imported) and ``scoopjax.parallel.use_all_cpu_cores`` can still set the device count."""


def __getattr__(name: str):
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'scoopjax' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))

__all__ = [
    "Bounds",
    "EvalResult",
    "HandParams",
    "ModelConfig",
    "Plan",
    "SearchConfig",
    "__version__",
    "evaluate",
    "plan",
    "plan_batch",
]
