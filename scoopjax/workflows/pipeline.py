"""From a scene cloud to one grasp: segment, list the candidate planes, plan on each, keep the best.

The steps behind ``scoopjax grasp`` as host-side library functions (the planning itself is the
jitted :func:`scoopjax.plan` core):

1. :func:`grasp_scene` segments a rendered ``SceneCloud`` (``scoopjax.perception.segment.segment_scene``);
   its candidate planes are the surfaces the object touches.
2. :func:`plan_on_planes` plans on each candidate plane with the *other* candidates as obstacle
   planes (the fingers, scoop and palm stay on their free side while sliding on this one), and
   picks the plan of highest fitness (the first on ties).
3. :func:`plan_fixed` is one such plan at fixed shapes: the cloud is resampled on the host to
   ``config.n_points`` slots with a validity mask and the obstacles are padded with far-away
   planes that never bind (:data:`DUMMY_OBSTACLE`) to a multiple of ``pad_obstacles``, so every
   call with the same configs runs one compiled program (datasets plan thousands of scenes).

Planes are any objects with ``normal`` ((3,) unit, out of the surface toward the object) and
``offset`` (n·p on the plane, m): ``segment.Plane`` and ``scene.TruePlane`` both qualify. By
default the plane's offset is passed to the planner (``use_plane_offset``): a partial view of an
object against a wall does not show its back, so the lowest *visible* point along the wall's
normal lies in front of the wall.

Frames and units: world frame, metres, radians.

Example:
  >>> from scoopjax.workflows import pipeline
  >>> from scoopjax.data import synthetic as scene
  >>> planes = [p for p in scene.wall_scene("apple").planes if p.touches]
  >>> [p.name for p in planes], pipeline.obstacle_rows(planes, 0).tolist()  # on the table, the wall bounds the hand
  (['table', 'wall'], [[0.0, -1.0, 0.0, -0.25]])
"""

from __future__ import annotations

import dataclasses
from typing import Any, Sequence

import numpy as np

DUMMY_OBSTACLE = (0.0, 0.0, 1.0, -10.0)
"""A padding obstacle row [n, c]: free side z ≥ −10 m, which no hand pose near a scene reaches."""


def obstacle_rows(planes: Sequence[Any], index: int, pad_to: int | None = None) -> np.ndarray:
    """Obstacle planes for sliding on ``planes[index]``: every other plane, as rows [n, c].

    Args:
      planes: candidate planes (``normal`` (3,) toward the object, ``offset`` m).
      index: the sliding plane's index in ``planes``.
      pad_to: pad with :data:`DUMMY_OBSTACLE` rows to the next multiple of this (None: no padding;
        zero rows then pad to one multiple).

    Returns:
      (K, 4) float32 rows [n_x, n_y, n_z, c] (world, free side n·p ≥ c, m).

    Example:
      >>> from scoopjax.data.synthetic import wall_scene
      >>> obstacle_rows(wall_scene("apple").planes, 0, pad_to=2).tolist()  # the wall, one dummy
      [[0.0, -1.0, 0.0, -0.25], [0.0, 0.0, 1.0, -10.0]]
    """
    rows = [[*np.asarray(q.normal, float), float(q.offset)] for i, q in enumerate(planes) if i != index]
    if pad_to is not None:
        if pad_to < 1:
            raise ValueError(f"pad_to must be a positive integer, got {pad_to}")
        k = max(pad_to, -(-len(rows) // pad_to) * pad_to)
        rows += [list(DUMMY_OBSTACLE)] * (k - len(rows))
    return np.asarray(rows, np.float32).reshape(-1, 4)


def plan_fixed(key, cloud: Any, plane_normal: Any, obstacles: Any = None, *, plane_offset: float | None = None,
               objective: str = "fo2", hand=None, bounds=None, config=None, search=None,
               split_population: bool = True):
    """:func:`scoopjax.plan` at fixed shapes: the cloud resampled on the host to ``config.n_points``.

    M ≥ N input points give N evenly strided ones, fewer are padded with masked slots — the same
    points :func:`scoopjax.plan` selects inside its compiled call, so the plans agree; here the
    compiled program depends only on N, the obstacle count and the static configs.

    Args:
      key: PRNG key of the search.
      cloud: (M, 3) object points, world frame, m.
      plane_normal: (3,) sliding-plane normal toward the object.
      obstacles: (K, 4) obstacle rows [n, c] or None (see :func:`obstacle_rows`).
      plane_offset: c of the plane n·p = c (m); None: the lowest cloud point along n.
      objective, hand, bounds, config, search: as in :func:`scoopjax.plan`.
      split_population: split the GA population over the JAX devices (a no-op on one device);
        False gives results that do not depend on the device count.

    Returns:
      The ``scoopjax.Plan``.

    Raises:
      ValueError: a bad cloud, normal, obstacle or setting (checked before anything compiles).

    Example:
      >>> plan_fixed(None, np.zeros((10, 3)), [0, 0, 1])
      Traceback (most recent call last):
      ...
      ValueError: cloud has 10 points; at least 32 are needed
    """
    from scoopjax.planning import planner

    return planner.plan(cloud, plane_normal, key=key, objective=objective, hand=hand, bounds=bounds, config=config,
                        search=search, plane_offset=plane_offset, obstacles=obstacles,
                        split_population=split_population)


@dataclasses.dataclass(frozen=True, eq=False)
class GraspChoice:
    """Plans on every candidate plane and the chosen one.

    Example:
      >>> c = GraspChoice(planes=(), plans=(), best=-1)
      >>> c.plan is None, c.plane is None, c.found
      (True, True, False)
      >>> GraspChoice(("floor",), (None,), -1, ("too flat",)).no_grasp_reason
      'too flat'
    """

    planes: tuple
    """The candidate planes, in the order planned."""
    plans: tuple
    """One ``Plan`` per plane (None where the target was rejected on it, see ``reasons``)."""
    best: int
    """Index of the plan of highest fitness (first on ties); −1 without a plan."""
    reasons: tuple = ()
    """Per plane, why the target is not a graspable object on it
    (``scoopjax.perception.plausibility``), or None; empty when not checked."""

    @property
    def plan(self):
        """The chosen ``Plan`` (None without planes).

        Example:
          >>> GraspChoice((), (), -1).plan is None
          True
        """
        return self.plans[self.best] if self.best >= 0 else None

    @property
    def plane(self):
        """The chosen sliding plane (None without planes).

        Example:
          >>> GraspChoice(("table",), ("plan",), 0).plane
          'table'
        """
        return self.planes[self.best] if self.best >= 0 else None

    @property
    def found(self) -> bool:
        """Whether the chosen plan is a grasp (``scoopjax.model.results.grasp_found``).

        Example:
          >>> GraspChoice((), (), -1).found
          False
        """
        from scoopjax.model.results import grasp_found

        return self.best >= 0 and grasp_found(self.plan)

    @property
    def no_grasp_reason(self) -> str:
        """Why there is no grasp ("" when there is): the plausibility reasons when no plane was
        planned, else the chosen plan's reason.

        Example:
          >>> GraspChoice((), (), -1).no_grasp_reason
          'no candidate plane'
        """
        if self.found:
            return ""
        if self.best < 0:
            return "; ".join(r for r in self.reasons if r) or "no candidate plane"
        return str(self.plan.no_grasp_reason)


def plan_on_planes(key, cloud: Any, planes: Sequence[Any], *, pad_obstacles: int | None = None,
                   use_plane_offset: bool = True, reasons: Sequence[str | None] | None = None,
                   **plan_kw: Any) -> GraspChoice:
    """Plan on each candidate plane (the others as obstacles) and keep the plan of highest fitness.

    Every plane's search uses the same ``key`` (as ``scoopjax grasp`` does).

    Args:
      key: PRNG key of the searches.
      cloud: (M, 3) object points, world frame, m.
      planes: candidate planes (``normal``, ``offset``), e.g. ``Segmentation.candidates``.
      pad_obstacles: pad each plane's obstacle rows to a multiple of this (fixed shapes); None:
        exactly the other planes.
      use_plane_offset: pass each plane's ``offset`` to the planner (else the lowest cloud point).
      reasons: optional per-plane plausibility verdicts (:func:`check_planes`): a plane with a
        reason is not planned on.
      **plan_kw: ``objective``, ``hand``, ``bounds``, ``config``, ``search``, ``split_population``
        (see :func:`plan_fixed`).

    Returns:
      A :class:`GraspChoice`.

    Raises:
      ValueError: no plane, or a cloud or plane the planner rejects.

    Example:
      >>> plan_on_planes(None, np.zeros((64, 3)), [])
      Traceback (most recent call last):
      ...
      ValueError: no candidate sliding plane touches the object
    """
    planes = tuple(planes)
    if not planes:
        raise ValueError("no candidate sliding plane touches the object")
    reasons = tuple(reasons) if reasons is not None else (None,) * len(planes)
    plans = []
    for i, pl in enumerate(planes):
        if reasons[i] is not None:
            plans.append(None)
            continue
        obs = obstacle_rows(planes, i, pad_obstacles)
        off = float(pl.offset) if use_plane_offset else None
        plans.append(plan_fixed(key, cloud, pl.normal, obs if len(obs) else None, plane_offset=off, **plan_kw))
    fit = [float(p.fitness) if p is not None else -np.inf for p in plans]
    best = int(np.argmax(fit)) if any(p is not None for p in plans) else -1
    return GraspChoice(planes, tuple(plans), best, reasons if any(r is not None for r in reasons) else ())


def check_planes(seg, planes: Sequence[Any], hand=None) -> tuple[str | None, ...]:
    """The plausibility verdict of the segmentation's target on each plane (None: plausible).

    ``scoopjax.perception.plausibility.check_target`` per plane: too few points, too small, too
    flat, larger than the hand, not touching or cut by the plane.

    Example:
      >>> import jax
      >>> from scoopjax.data import synthetic as scene
      >>> from scoopjax.perception import segment
      >>> spec = scene.table_scene("apple")
      >>> seg = segment.segment_scene(scene.render(jax.random.key(0), spec, spec.camera(160, 120)))
      >>> check_planes(seg, seg.candidates)
      (None,)
    """
    from scoopjax.perception import plausibility

    return tuple(plausibility.check_target(seg, pl, hand) for pl in planes)


def grasp_segmentation(key, seg, *, planes: Sequence[Any] | None = None, **plan_kw: Any) -> GraspChoice:
    """Plan on a segmentation's candidate planes (or the given ones) where its target is plausible.

    Args:
      key: PRNG key of the searches.
      seg: a ``scoopjax.perception.types.Segmentation``.
      planes: the planes to plan on (default ``seg.candidates``).
      **plan_kw: see :func:`plan_on_planes` (``hand`` also sets the plausibility thresholds).

    Returns:
      A :class:`GraspChoice`; ``found`` is False with ``no_grasp_reason`` saying why when the
      target is implausible on every plane.

    Raises:
      ValueError: no candidate plane.

    Example:
      >>> import jax
      >>> from types import SimpleNamespace
      >>> from scoopjax.data import synthetic as scene
      >>> from scoopjax.perception import segment
      >>> spec = scene.table_scene("apple")
      >>> seg = segment.segment_scene(scene.render(jax.random.key(0), spec, spec.camera(160, 120)))
      >>> far = SimpleNamespace(normal=np.array([0.0, 0.0, 1.0]), offset=-0.5, touches=False, gap=0.5, kind="floor")
      >>> c = grasp_segmentation(None, seg, planes=[far])  # 0.5 m below the table: nothing is planned
      >>> c.found, c.no_grasp_reason
      (False, 'not touching the plane: its lowest point is 530 mm above it (above the finger joints, 85 mm)')
    """
    planes = tuple(seg.candidates if planes is None else planes)
    if not planes:
        raise ValueError("no candidate sliding plane touches the object")
    return plan_on_planes(key, seg.object_cloud, planes, reasons=check_planes(seg, planes, plan_kw.get("hand")),
                          **plan_kw)


def grasp_scene(key, cloud, *, segment_key: Any = 0, segment_config=None, **plan_kw: Any):
    """Segment a rendered scene and plan on its candidate planes: ``(Scene, GraspChoice)``.

    The target is checked on each plane first (:func:`check_planes`): an implausible one gets no
    plan, and the choice says why.

    Args:
      key: PRNG key of the searches.
      cloud: a ``scoopjax.data.synthetic.SceneCloud`` (``scene.render``).
      segment_key: RANSAC seed of the segmentation.
      segment_config: a ``segment.SegmentConfig`` (default tolerances).
      **plan_kw: see :func:`plan_on_planes`.

    Returns:
      The ``segment.Segmentation`` and the :class:`GraspChoice` on its candidates.

    Raises:
      ValueError: the segmentation found no plane, no object or no candidate plane.

    Example:
      >>> import jax
      >>> from scoopjax.data import synthetic as scene
      >>> spec = scene.table_scene("apple")
      >>> empty = scene.render(jax.random.key(0), spec, scene.Camera.kinect((0, 0, 3.0), (0, 0, 5.0), 32, 24))
      >>> grasp_scene(None, empty)  # the camera looks away: nothing to segment
      Traceback (most recent call last):
      ...
      ValueError: no valid point: the cloud (depth image) is all NaN or infinite
    """
    from scoopjax.perception import segment

    cfg = segment.SegmentConfig() if segment_config is None else segment_config
    seg = segment.segment_scene(cloud, key=segment_key, config=cfg)
    return seg, grasp_segmentation(key, seg, **plan_kw)


def segment_capture(capture, *, up=None, target_pixel=None, target_id: int | None = None, target=None,
                    key: Any = 0, config=None, instances=None):
    """Segment a real RGB-D :class:`scoopjax.perception.sensors.Capture` (organised, its optical axis).

    Args:
      capture: from ``scoopjax.perception.sensors.load_capture`` (or ``scoopjax.perception.rosbag.read_rosbag``).
      up: optional (3,) anti-gravity direction in the world frame (with a camera pose: usually
        +z; default: the normal of the largest plane the target touches).
      target_pixel: optional (u, v) pixel of the object; target_id: optional object id;
        target: optional (3,) world point on the object.
      key: RANSAC seed; config: a ``SegmentConfig``.
      instances: optional (H, W) int instance labels from another segmenter (0 = none), see
        ``scoopjax.perception.segment.segment``.

    Returns:
      The ``Segmentation`` (masks over the image's pixels, row-major).

    Example:
      >>> import numpy as np
      >>> from scoopjax.perception import sensors
      >>> K = sensors.Intrinsics(200.0, 200.0, 79.5, 59.5)
      >>> v, u = np.mgrid[:120, :160]
      >>> z = 0.8 / (1 + 0.6 * (v - 59.5) / 200.0)  # a floor 0.8 m along the axis, tilted 31 deg
      >>> z = np.where((abs(u - 80) < 12) & (abs(v - 60) < 12), z - 0.05, z)  # a 5 cm box on it
      >>> seg = segment_capture(sensors.load_capture(z, K), target_pixel=(80, 60))
      >>> seg.candidates[0].kind, seg.objects[seg.target_id].n_points > 100
      ('table', True)
    """
    from scoopjax.perception import segment

    cfg = segment.SegmentConfig() if config is None else config
    return segment.segment(capture.points, capture.viewpoint, axis=capture.axis, up=up, key=key, config=cfg,
                           target_pixel=target_pixel, target_id=target_id, target=target, instances=instances)
