"""The front door: :func:`plan`, :func:`plan_batch` and :func:`evaluate` (re-exported as
``scoopjax.plan`` … by ``scoopjax/__init__.py``).

One call plans, or evaluates, a problem: an object cloud and the plane the scoop slides on, or a
:class:`~scoopjax.model.problem.Problem` prepared once. The planner
(:mod:`scoopjax.planning.planner`) does the work; with ``verify`` the sim verifier
(:mod:`scoopjax.workflows.verify`) executes the search's best candidates in physics and chooses
among them. Imports point one way: ``model`` ← ``planning`` ← ``workflows`` ← this module; the
planning package never imports the simulator, and importing this module imports neither MuJoCo
nor ``scoopjax.sim`` (the verifier imports them inside the functions that simulate).

Where each input is checked, once:

* the cloud, the plane normal, its offset, the reference axis and the obstacles:
  :meth:`Problem.build <scoopjax.model.problem.Problem.build>` (``model.cloud.validate``), on
  the planner's path and on the verifier's alike (the verifier builds the Problem once and hands
  it to the planner);
* the settings (objective, bounds, top-k, refine, robust): ``planning.core.settings`` and
  :func:`scoopjax.planning.planner.plan`;
* with a cloud, whether the target is a graspable object on that plane at all
  (``scoopjax.perception.plausibility``, before anything compiles): not larger than the hand or
  the scoop, not too small or flat, touching the plane.

Example:
  >>> import numpy as np
  >>> from scoopjax import api
  >>> from scoopjax.model.config import ModelConfig
  >>> rng = np.random.default_rng(0)
  >>> v = rng.normal(size=(256, 3)); v /= np.linalg.norm(v, axis=1, keepdims=True)
  >>> p = api.plan(0.0375 * v + [0, 0, 0.0375], [0, 0, 1], config=ModelConfig(n_points=256))
  >>> bool(p.grasp_found), p.x.shape
  (True, (5,))
"""

from __future__ import annotations

from typing import Any, Literal, overload

import numpy as np

from scoopjax.model.cloud import check_up as cloud_check_up
from scoopjax.model.config import ModelConfig
from scoopjax.model.hand import HandParams
from scoopjax.model.problem import Problem
from scoopjax.model.results import Bounds, Plan
from scoopjax.planning import planner
from scoopjax.planning.planner import evaluate
from scoopjax.planning.search import SearchConfig
from scoopjax.types import Array
from scoopjax.workflows.verify import VerifiedPlan, VerifyConfig, plan_verified

__all__ = ["evaluate", "plan", "plan_batch"]


def _verify_option(verify: Any) -> VerifyConfig | None:
    """The :class:`VerifyConfig` of ``plan(verify=...)`` (None: no verification).

    Example:
      >>> _verify_option(None) is None, _verify_option(True) == VerifyConfig()
      (True, True)
    """
    if verify is None or verify is False:
        return None
    if verify is True:
        return VerifyConfig()
    if not isinstance(verify, VerifyConfig):
        raise ValueError(f"verify must be None, True or a scoopjax.VerifyConfig (e.g. VerifyConfig(candidates=8)), "
                         f"got {verify!r}")
    return verify


# The return type by ``verify`` (the other options, typed on the implementation, pass through).
@overload
def plan(cloud: Any, plane_normal: Any = ..., *, verify: Literal[False] | None = ..., **options: Any) -> Plan: ...


@overload
def plan(cloud: Any, plane_normal: Any = ..., *, verify: VerifyConfig | Literal[True], **options: Any) -> VerifiedPlan: ...


def plan(
    cloud: Any,
    plane_normal: Any = None,
    *,
    key: Array | None = None,
    objective: str = "fo2",
    hand: HandParams | None = None,
    bounds: Bounds | None = None,
    config: ModelConfig | None = None,
    search: SearchConfig | None = None,
    plane_offset: float | None = None,
    reference_axis: Any = None,
    obstacles: Any = None,
    refine: Any = None,
    robust: Any = None,
    perturbation: Any = None,
    top_k: int | None = None,
    top_k_tolerance: float = 0.02,
    split_population: bool = True,
    verify: VerifyConfig | bool | None = None,
    up: Any = (0.0, 0.0, 1.0),
) -> Plan | VerifiedPlan:
    """Plan the SSG's pre-grasp configuration for a problem; optionally verify it in physics first.

    Runs the paper's genetic algorithm (or another evosax algorithm, ``search.algorithm``) on
    fo1 or fo2 inside one compiled call; the same key gives the same plan, bit for bit, and a
    second call with the same point count and static configs does not recompile. With ``verify``
    the search's K best distinct candidates are then executed in C MuJoCo (MJX on a GPU) on a
    collision model built from the cloud, under M perturbations of the object's start pose, and
    the most successful one is chosen (:func:`scoopjax.workflows.verify.plan_verified`).

    With ``verify=None`` (the default) this is :func:`scoopjax.planning.planner.plan` called with
    the same arguments: the same compiled program and the same result, with no extra compile and
    no simulator imported.

    Args:
      cloud: a prepared :class:`~scoopjax.Problem`, or (M, 3) object points in the world frame (m),
        the one-line shortcut for ``plan(Problem.build(cloud, plane_normal, ...))``.
      plane_normal: (3,) normal of the surface the scoop slides on (table, wall, another object's
        face…), pointing out of it toward the object (with a cloud only).
      key: PRNG key (default ``jax.random.key(0)``). With ``verify`` it is split into the
        search's key and the perturbations' keys, so the rank-0 candidate is the plan of
        ``plan(cloud, key=jax.random.split(key, 3)[0])``.
      objective: ``"fo2"`` (GII + A_scoop/A_tot, the paper's) or ``"fo1"`` (GII); ``"fo2_robust"``
        or ``"fo1_robust"`` maximise the mean (or lower quantile) over sampled perturbations
        instead (``scoopjax.planning.robust``).
      hand: hand dimensions (default ``HandParams()``); with ``verify`` also the simulated hand.
      bounds: bounds of x (default ``Bounds.default()``; narrow γ to the arm's reach, d near a
        second wall).
      config: static model configuration (default ``ModelConfig()``; with a cloud only).
      search: static search configuration, the GA's own hyper-parameters included (population
        50, ≤ 10 generations by default; :class:`~scoopjax.SearchConfig`).
      plane_offset: offset c of the plane n·p = c (m, default the lowest cloud point along n;
        with a cloud only).
      reference_axis: (3,) world axis fixing γ = 0 (e.g. toward the robot base; with a cloud only).
      obstacles: extra planes the fingers must not cross ((K, 4) rows [n, c], free n·p ≥ c, or
        (normal, point) pairs), e.g. a wall next to the object or a box's walls (with a cloud
        only). With ``verify`` they are simulated as 4 cm slabs behind the planes (oriented boxes
        where a normal is not a world axis; ``plan_verified`` also takes ``environment`` boxes).
      refine: opt-in gradient refinement of the search's best x on the smooth surrogate
        (``scoopjax.planning.refine``): ``True`` for ``RefineConfig()``, or a ``RefineConfig``. The result
        is kept only where the exact fitness improved; it compiles once more per config. Not
        with ``verify``.
      robust, perturbation: with a robust objective, the ``robust.RobustConfig`` (default
        ``RobustConfig()``) and ``robust.Perturbation`` (default ``Perturbation.default()``).
      top_k: K ≥ 1 to get up to K ranked, distinct candidates instead of one plan: a batched
        :class:`~scoopjax.Plan` (leading axis K' ≤ K, fewer when the search saw fewer distinct
        points) whose first entry is the plan ``top_k=None`` returns, bit for bit, followed by the
        best other points the search evaluated, fitness descending. Compiles once more per K.
        Not with ``verify`` (which takes ``verify.candidates`` candidates itself).
      top_k_tolerance: two candidates are distinct when at least one variable differs by more
        than this fraction of its bound range (static; default 2 %; also the distinctness of
        the verified candidates).
      split_population: split each generation over the JAX devices (a no-op on one device);
        False gives results that do not depend on the device count.
      verify: None (default): no simulation. A :class:`~scoopjax.VerifyConfig` (or ``True`` for
        ``VerifyConfig()``): sim-verified planning, K = ``verify.candidates`` candidates × M =
        ``verify.perturbations`` start-pose perturbations on the cloud model (see
        :mod:`scoopjax.workflows.verify` for the model and its limits, and for selection bias).
      up: (3,) the world direction against gravity (default +z, MuJoCo's and most robots'
        world). A ``plane_normal`` pointing down against it (a ceiling, almost always a flipped
        normal) is refused, as the CLI does; give ``up`` for a cloud in a frame that is not
        z-up, or ``None`` for a frame without gravity (no check).

    Returns:
      Without ``verify``: the :class:`~scoopjax.Plan` (or the (K',) batch of candidates with
      ``top_k``). Check :attr:`Plan.grasp_found` before executing it.

      With ``verify``: a :class:`~scoopjax.VerifiedPlan`, not a bare Plan. Execute ``result.plan``
      (the chosen candidate's Plan) only if ``result.verified``; ``result.candidates`` holds every
      candidate's model fitness, simulated successes out of M and failure kinds, and
      ``result.timings`` how long each stage took. A Plan cannot carry those records: it is a
      jit-compatible pytree of arrays shared by every compiled program (``plan_batch``,
      ``evaluate``, the stored programs), so host records (strings, timings, a MuJoCo scene)
      cannot become its leaves. The return type follows the argument: ``verify=None`` always
      gives a Plan, a VerifyConfig always a VerifiedPlan.

    Raises:
      ValueError: a bad cloud, normal, offset, reference axis, obstacle, bound, objective or
        config (the message names the input and the fix); a normal pointing down against
        ``up``; a ``verify`` that is not a
        VerifyConfig; ``verify`` with ``top_k`` or ``refine``; plane arguments with a Problem.
      scoopjax.perception.plausibility.NoGrasp: (a ValueError) with a cloud, a target that is no
        object the hand could grasp on that plane (too small or flat, larger than the hand or the
        scoop, more than 30 mm from a given plane), with the reason. A prepared Problem is not
        checked.

    Example:
      >>> import numpy as np
      >>> rng = np.random.default_rng(0)
      >>> v = rng.normal(size=(256, 3)); v /= np.linalg.norm(v, axis=1, keepdims=True)
      >>> ball, cfg = 0.0375 * v + [0, 0, 0.0375], ModelConfig(n_points=256)
      >>> p = plan(ball, [0, 0, 1], config=cfg)  # verify=None: the planner's own call
      >>> bool(p.fitness > 0.2), p.x.shape, bool(p.grasp_found)
      (True, (5,), True)
      >>> bool((p.x == planner.plan(ball, [0, 0, 1], config=cfg).x).all())
      True
      >>> plan(ball, [0, 0, 1], verify=VerifyConfig(candidates=4), top_k=4)
      Traceback (most recent call last):
      ...
      ValueError: plan: verify= cannot be combined with top_k= (verification plans with top_k=verify.candidates itself)
    """
    if up is not None:
        cloud_check_up(plane_normal if not isinstance(cloud, Problem) else np.asarray(cloud.plane_normal), up)
    if plane_normal is not None and not isinstance(cloud, Problem):
        from scoopjax.perception import plausibility  # the one home of the rule (issue 27)

        plausibility.check_front_door(cloud, plane_normal, plane_offset, hand)
    vc = _verify_option(verify)
    if vc is None:
        return planner.plan(cloud, plane_normal, key=key, objective=objective, hand=hand, bounds=bounds,
                            config=config, search=search, plane_offset=plane_offset, reference_axis=reference_axis,
                            obstacles=obstacles, refine=refine, robust=robust, perturbation=perturbation,
                            top_k=top_k, top_k_tolerance=top_k_tolerance, split_population=split_population)
    why = {"top_k": "verification plans with top_k=verify.candidates itself",
           "refine": "the verified candidates are the search's own points; leave refine out"}
    for name, v in (("top_k", top_k), ("refine", refine)):
        if v is not None and v is not False:
            raise ValueError(f"plan: verify= cannot be combined with {name}= ({why[name]})")
    kw = {k: v for k, v in (("bounds", bounds), ("config", config), ("search", search),
                            ("reference_axis", reference_axis), ("robust", robust),
                            ("perturbation", perturbation)) if v is not None}
    return plan_verified(cloud, plane_normal, key=key, verify=vc, plane_offset=plane_offset, obstacles=obstacles,
                         hand=hand, objective=objective, top_k_tolerance=top_k_tolerance,
                         split_population=split_population, **kw)


def plan_batch(clouds: Any, plane_normals: Any = None, *, up: Any = (0.0, 0.0, 1.0), **options: Any) -> Plan:
    """Plan many problems in one compiled call: :func:`scoopjax.planning.planner.plan_batch`
    (the same arguments, the same compiled program and bits) behind the front door's ``up`` check.

    Args:
      clouds: B prepared Problems, or B (M_b, 3) clouds (m, world).
      plane_normals: with clouds only: (3,) for all, or (B, 3).
      up: as in :func:`plan`: a normal pointing down against it is refused (``None``: no check).
      **options: ``key`` or ``keys``, ``objective``, ``hand``, ``bounds``, ``config``, ``search``,
        ``reference_axis``, ``obstacles``, ``batch_size`` (see the planner's ``plan_batch``).

    Returns:
      A :class:`~scoopjax.Plan` whose arrays have a leading axis B. Unlike :func:`plan`, a batch
      is not checked for plausibility (one implausible cloud must not cost the others their
      plans): read each entry's ``grasp_found``, or check a cloud first with
      ``scoopjax.perception.plausibility.check_front_door``.

    Raises:
      ValueError: as the planner's, and a normal pointing down against ``up``.

    Example:
      >>> v = np.random.default_rng(0).normal(size=(256, 3)); v /= np.linalg.norm(v, axis=1, keepdims=True)
      >>> ball = 0.0375 * v + [0, 0, 0.0375]
      >>> pb = plan_batch([ball, ball], [0, 0, 1], config=ModelConfig(n_points=256))
      >>> len(pb), pb.x.shape
      (2, (2, 5))
      >>> plan_batch([ball], [0, 0, -1])
      Traceback (most recent call last):
      ...
      ValueError: plane_normal 0 0 -1 points down (against up 0 0 1): the scoop would slide under a ceiling; the normal points out of the surface toward the object, so flip it (or give up if the cloud's frame is not z-up)
    """
    if up is not None:
        if plane_normals is not None:
            normals = np.asarray(plane_normals, dtype=float)
        else:
            normals = np.asarray([np.asarray(c.plane_normal) for c in clouds if isinstance(c, Problem)])
        for row in normals.reshape(-1, 3) if normals.size % 3 == 0 and normals.size else ():
            cloud_check_up(row, up)
    return planner.plan_batch(clouds, plane_normals, **options)
