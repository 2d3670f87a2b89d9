"""The planning problem: an object cloud, its sliding plane and obstacles, validated and prepared
once on the host.

:class:`Problem` is what ``scoopjax.evaluate``, ``scoopjax.plan`` and ``scoopjax.plan_batch``
take. It is built once (``Problem.build``: host-side validation, resampling to
``config.n_points``, then one compiled call that expresses the cloud in the plane frame P and
rasterises its footprint) and is then a traced pytree: the same problem can be evaluated and
planned on any number of times without rebuilding the cloud frame or the footprint, and new
problems of the same shapes reuse the compiled programs.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from scoopjax.model import cloud as cloud_lib
from scoopjax.model import geometry
from scoopjax.model import objective as obj_lib
from scoopjax.model.config import ModelConfig
from scoopjax.model.hand import HandParams
from scoopjax.types import Array, pytree_dataclass, static_field

DEFAULT_HAND = HandParams()
"""The default hand (``HandParams()``)."""
DEFAULT_CONFIG = ModelConfig()
"""The default static model configuration (``ModelConfig()``)."""


@pytree_dataclass
class Problem:
    """One planning problem in the sliding-plane frame P, prepared once (see the module doc).

    Built by :meth:`Problem.build`; a frozen pytree whose leaves are traced and whose ``config``
    is static (part of the structure, so it keys the compiled programs).

    Example:
      >>> import jax, numpy as np
      >>> v = np.random.default_rng(0).normal(size=(100, 3))
      >>> ball = 0.03 * v / np.linalg.norm(v, axis=1, keepdims=True) + [0.0, 0.0, 0.03]
      >>> cfg = ModelConfig(n_points=64, area_grid=32)
      >>> pr = jax.eval_shape(lambda: Problem.build(ball, [0, 0, 1], config=cfg))  # shapes only
      >>> pr.cloud.points_plane.shape, pr.footprint.occupancy.shape, pr.obstacles_plane.shape
      ((64, 3), (32, 32), (0, 4))
    """

    cloud: cloud_lib.ObjectCloud
    """The object cloud resampled to N = ``config.n_points`` points, in P (m), with its mask, the
    pose of P in the world, the object centre and radius."""
    footprint: obj_lib.Footprint
    """The object's footprint on the plane (scoop-area raster, ``config.area_grid`` cells a side)."""
    obstacles_plane: Array
    """(K, 4) extra obstacle planes [n, c] in P (unit n; free where n·p ≥ c, m); K may be 0."""
    plane_normal: Array
    """(3,) unit sliding-plane normal in the world, pointing toward the object."""
    config: ModelConfig = static_field()
    """The static model configuration the problem was prepared for."""

    @property
    def T_world_plane(self) -> Array:
        """(4, 4) pose of the plane frame P in the world (m).

        Example:
          >>> import jax, numpy as np
          >>> pts = np.random.default_rng(0).uniform(-0.03, 0.03, (100, 3)) + [0.5, 0.0, 0.03]
          >>> pr = Problem.build(pts, [0, 0, 1], config=ModelConfig(n_points=64, area_grid=32))
          >>> pr.T_world_plane.shape, np.asarray(pr.T_world_plane[3]).tolist()
          ((4, 4), [0.0, 0.0, 0.0, 1.0])
        """
        return self.cloud.T_world_plane

    @property
    def object_center(self) -> Array:
        """(3,) object centre (centroid of the valid points) in the world (m).

        Example:
          >>> pts = np.random.default_rng(0).uniform(-0.03, 0.03, (100, 3)) + [0.5, 0.0, 0.03]
          >>> pr = Problem.build(pts, [0, 0, 1], config=ModelConfig(n_points=64, area_grid=32))
          >>> [round(float(v), 2) for v in pr.object_center]
          [0.5, 0.0, 0.03]
        """
        return geometry.transform(self.cloud.T_world_plane, self.cloud.center_plane[None])[0]

    @staticmethod
    def build(
        cloud: Any,
        plane_normal: Any,
        *,
        plane_offset: float | None = None,
        reference_axis: Any = None,
        obstacles: Any = None,
        config: ModelConfig | None = None,
    ) -> "Problem":
        """Validate a cloud and its sliding plane on the host and prepare them (one compiled call).

        Args:
          cloud: (M, 3) object points in the world frame (m).
          plane_normal: (3,) normal of the surface the scoop slides on, out of it toward the object.
          plane_offset: offset c of the plane n·p = c (m); default the lowest cloud point along n.
          reference_axis: (3,) world axis that fixes γ = 0 (default: world x, or y if x ∥ n).
          obstacles: extra planes the fingers must not cross: (K, 4) rows [n, c] in the world
            (free side n·p ≥ c) or a list of (normal, point) pairs.
          config: static model configuration (default ``ModelConfig()``); N = ``config.n_points``.

        Returns:
          The :class:`Problem`.

        Raises:
          ValueError: a bad cloud, normal, offset, reference axis or obstacle; the message names
            the input and the fix (e.g. a cloud in millimetres, a normal pointing into the surface).

        Example:
          >>> Problem.build(np.zeros((10, 3)), [0, 0, 1])
          Traceback (most recent call last):
          ...
          ValueError: cloud has 10 points; at least 32 are needed
        """
        config = DEFAULT_CONFIG if config is None else config
        if not isinstance(config, ModelConfig):
            raise ValueError(f"config must be a scoopjax.ModelConfig, got {type(config).__name__}")
        pts, mask, n, off, ref, obs = host_inputs(cloud, plane_normal, plane_offset=plane_offset,
                                                  reference_axis=reference_axis, obstacles=obstacles, config=config)
        return _prepare_jit(pts, mask, n, off, ref, obs, config=config)


def as_problem(cloud: Any, plane_normal: Any = None, *, plane_offset: float | None = None, reference_axis: Any = None,
               obstacles: Any = None, config: ModelConfig | None = None) -> Problem:
    """The :class:`Problem` of a public call: ``cloud`` itself when it is one (the plane arguments
    must then be left out), else ``Problem.build`` of the cloud and its plane.

    Args:
      cloud: a :class:`Problem`, or (M, 3) object points in the world frame (m).
      plane_normal, plane_offset, reference_axis, obstacles, config: as in :meth:`Problem.build`
        (with a cloud only; ``plane_normal`` is then required).

    Returns:
      The :class:`Problem`.

    Raises:
      ValueError: plane arguments given with a Problem, or a cloud without ``plane_normal``.

    Example:
      >>> as_problem(np.zeros((64, 3)))
      Traceback (most recent call last):
      ...
      ValueError: give plane_normal with a cloud (or pass a scoopjax.Problem)
    """
    if isinstance(cloud, Problem):
        given = [name for name, v in (("plane_normal", plane_normal), ("plane_offset", plane_offset),
                                      ("reference_axis", reference_axis), ("obstacles", obstacles),
                                      ("config", config)) if v is not None]
        if given:
            raise ValueError(f"the Problem already holds its plane, obstacles and config: leave out "
                             f"{', '.join(given)} (or build a new Problem with them)")
        return cloud
    if plane_normal is None:
        raise ValueError("give plane_normal with a cloud (or pass a scoopjax.Problem)")
    return Problem.build(cloud, plane_normal, plane_offset=plane_offset, reference_axis=reference_axis,
                         obstacles=obstacles, config=config)


def host_inputs(cloud, plane_normal, *, plane_offset=None, reference_axis=None, obstacles=None,
                config: ModelConfig) -> tuple:
    """Host-side validation and resampling: the inputs of :func:`prepare` as NumPy arrays.

    Args:
      cloud, plane_normal, plane_offset, reference_axis, obstacles, config: as in
        :meth:`Problem.build`.

    Returns:
      ``(points, mask, normal, offset, reference_axis, obstacles)``: (N, 3) world points resampled
      to ``config.n_points`` (strided, or padded), (N,) bool validity, the (3,) unit normal, the
      offset (float32 or None), the (3,) reference axis (or None) and (K, 4) obstacle rows.

    Example:
      >>> pts = np.random.default_rng(0).uniform(-0.03, 0.03, (100, 3)) + [0, 0, 0.03]
      >>> p, m, n, off, ref, obs = host_inputs(pts, [0, 0, 2], config=ModelConfig(n_points=64))
      >>> p.shape, int(m.sum()), n.tolist(), off, ref, obs.shape
      ((64, 3), 64, [0.0, 0.0, 1.0], None, None, (0, 4))
    """
    pts, n = cloud_lib.validate(cloud, plane_normal, plane_offset=plane_offset, reference_axis=reference_axis)
    obs = cloud_lib.validate_obstacles(obstacles)
    off = None if plane_offset is None else np.float32(plane_offset)
    ref = None if reference_axis is None else np.asarray(reference_axis, np.float32)
    # Resample on the host, with the indices ``cloud.prepare`` would use inside: the compiled
    # programs then depend on ``config.n_points`` only, not on the input's point count.
    idx, mask = cloud_lib.resample_indices(len(pts), config.n_points)
    return pts[idx], mask, n, off, ref, obs


def prepare_problem(pts, n, off, ref, obs, config: ModelConfig, mask=None):
    """Traced preparation: the cloud in P, its footprint and the obstacles in P.

    Args:
      pts: (M, 3) validated world cloud (m); n: (3,) unit plane normal in the world;
      off: () plane offset (m) or None (the lowest point along n);
      ref: (3,) world reference axis for γ = 0, or None; obs: (K, 4) world obstacle planes
      [n, c] (free where n·p ≥ c); config: static config (``n_points`` fixes N);
      mask: optional (M,) bool validity.

    Returns:
      ``(ObjectCloud, Footprint, (K, 4) obstacle planes in P)``, the cloud resampled to N points.

    Example:
      >>> v = np.random.default_rng(0).normal(size=(100, 3)).astype(np.float32)
      >>> ball = 0.03 * v / np.linalg.norm(v, axis=1, keepdims=True) + np.float32([0, 0, 0.03])
      >>> cfg = ModelConfig(n_points=64, area_grid=32)
      >>> prep = lambda p: prepare_problem(p, jnp.array([0.0, 0.0, 1.0]), None, None, jnp.zeros((1, 4)), cfg)
      >>> oc, fp, obs = jax.eval_shape(prep, ball)  # shapes only, nothing compiled
      >>> oc.points_plane.shape, fp.occupancy.shape, obs.shape
      ((64, 3), (32, 32), (1, 4))
    """
    oc = cloud_lib.prepare(pts, n, n_points=config.n_points, plane_offset=off, reference_axis=ref, mask=mask)
    fp = obj_lib.footprint(oc.points_plane, oc.mask, config)
    return oc, fp, obj_lib.obstacles_to_plane(obs, oc.R_world_plane, oc.origin_world)


def prepare(pts, mask, n, off, ref, obs, *, config: ModelConfig) -> Problem:
    """Traced: the :class:`Problem` of validated host inputs (see :func:`host_inputs`).

    Example:
      >>> pts = np.random.default_rng(0).uniform(-0.03, 0.03, (100, 3)) + [0.0, 0.0, 0.03]
      >>> cfg = ModelConfig(n_points=64, area_grid=32)
      >>> pr = jax.eval_shape(lambda: prepare(*host_inputs(pts, [0, 0, 1], config=cfg), config=cfg))
      >>> pr.cloud.points_plane.shape, pr.config.n_points
      ((64, 3), 64)
    """
    oc, fp, obs_p = prepare_problem(pts, n, off, ref, obs, config, mask)
    return Problem(cloud=oc, footprint=fp, obstacles_plane=obs_p, plane_normal=jnp.asarray(n), config=config)


_prepare_jit = jax.jit(prepare, static_argnames=("config",))


def stack(problems: Any) -> Problem:
    """One :class:`Problem` whose leaves have a leading axis B, from B problems of equal shapes.

    Args:
      problems: a sequence of B problems with the same config, point count and obstacle count.

    Returns:
      The stacked :class:`Problem` (e.g. for ``plan_batch``).

    Raises:
      ValueError: an empty sequence, or problems whose configs or shapes differ.

    Example:
      >>> stack([])
      Traceback (most recent call last):
      ...
      ValueError: need at least one Problem
    """
    problems = list(problems)
    if not problems:
        raise ValueError("need at least one Problem")
    for i, p in enumerate(problems):
        if not isinstance(p, Problem):
            raise ValueError(f"problem {i} is a {type(p).__name__}, not a scoopjax.Problem (use Problem.build)")
    ref = jax.tree_util.tree_structure(problems[0])
    shapes = [jnp.shape(v) for v in jax.tree_util.tree_leaves(problems[0])]
    for i, p in enumerate(problems[1:], 1):
        if jax.tree_util.tree_structure(p) != ref or [jnp.shape(v) for v in jax.tree_util.tree_leaves(p)] != shapes:
            raise ValueError(f"problem {i} differs from problem 0 in its config, point count or obstacle count; "
                             "build every problem with the same config and the same number of obstacles")
    return jax.tree_util.tree_map(lambda *v: jnp.stack(v), *problems)
