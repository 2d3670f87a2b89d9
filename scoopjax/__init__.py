"""scoopjax: grasp planning for the Soft ScoopGripper in JAX, with MuJoCo/MJX execution.

Public API (everything else is internal):

* :class:`Problem` (a cloud, its sliding plane and obstacles, prepared once) →
  :func:`plan`, :func:`plan_batch` → :class:`Plan`; :class:`Bounds`, :class:`SearchConfig`
* ``plan(..., verify=VerifyConfig(...))`` → :class:`VerifiedPlan`: sim-verified planning
  (``scoopjax.workflows.verify``; the public :func:`plan` is defined there and calls
  ``scoopjax.planning.planner.plan`` unchanged when ``verify`` is None)
* :func:`evaluate` → :class:`EvalResult`
* :class:`HandParams` (the SSG's dimensions), :class:`ModelConfig` (static model settings)
* modules: ``scoopjax.model.quality`` (grasp matrix, GII), ``scoopjax.data.objects`` (the paper's objects),
  ``scoopjax.data.synthetic`` (clouds, RGB-D scenes), ``scoopjax.perception.segment`` (planes, object cluster),
  ``scoopjax.sim`` (MuJoCo/MJX execution), ``scoopjax.viz`` (pictures)

Importing scoopjax starts no JAX backend, so ``jax_num_cpu_devices`` (or
``scoopjax.planning.parallel.use_all_cpu_cores``) can still be set after ``import scoopjax``
(``tests/test_problem.py`` checks it).

Example (the names above are re-exported here; see :func:`plan` for a planning run):
  >>> import scoopjax
  >>> scoopjax.HandParams().scoop_length, scoopjax.ModelConfig().n_points
  (0.16, 1024)
  >>> all(hasattr(scoopjax, n) for n in scoopjax.__all__), "plan" in scoopjax.__all__
  (True, True)
"""

from scoopjax.model.config import ModelConfig
from scoopjax.model.hand import HandParams
from scoopjax.model.problem import Problem
from scoopjax.model.results import Bounds, EvalResult, Plan
from scoopjax.planning.planner import evaluate, plan_batch
from scoopjax.planning.search import SearchConfig
from scoopjax.workflows.verify import (  # host level: imports neither mujoco nor scoopjax.sim
    VerifiedPlan,
    VerifyConfig,
    plan,
)

__version__ = "0.1.0"

__all__ = [
    "Bounds",
    "EvalResult",
    "HandParams",
    "ModelConfig",
    "Plan",
    "Problem",
    "SearchConfig",
    "VerifiedPlan",
    "VerifyConfig",
    "__version__",
    "evaluate",
    "plan",
    "plan_batch",
]
