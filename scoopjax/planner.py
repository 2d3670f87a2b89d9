"""Public jit boundaries: :func:`evaluate` (x → fitness and contacts) and :func:`plan`.

Host-side validation happens here, before tracing; everything inside the jitted cores is pure JAX
with static shapes. A second call with the same point count and static config never recompiles.
"""

from __future__ import annotations

import functools
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from scoopjax import cloud as cloud_lib
from scoopjax import contact, geometry, objective as obj_lib
from scoopjax.config import ModelConfig
from scoopjax.hand import HandParams
from scoopjax.types import Array, pytree_dataclass

DEFAULT_HAND = HandParams()
DEFAULT_CONFIG = ModelConfig()


@pytree_dataclass
class EvalResult:
    """What :func:`evaluate` returns (arrays gain a leading P for a batch of x)."""

    fitness: Array
    """fo1 or fo2 (dimensionless; 0 for infeasible poses or grasps no finger touches)."""
    gii: Array
    """Grasp Isotropy Index (in the configured length unit; mm by default)."""
    area_ratio: Array
    """A_scoop / A_tot in [0, 1]."""
    feasible: Array
    """bool: the open hand reaches the pose without passing through the object."""
    contact_points: Array
    """(C, 3) contact positions in the world frame (m): finger links (right 1–4, left 1–4),
    support (scoop), palm; only those with ``contact_mask`` exist."""
    contact_normals: Array
    """(C, 3) contact normals in the world frame, pointing into the object."""
    contact_mask: Array
    """(C,) bool."""
    q: Array
    """(2, n) final flexion angles of the right and left finger (rad)."""
    T_world_hand: Array
    """(4, 4) pose of the hand frame H in the world (m)."""


def _prepare_inputs(cloud, plane_normal, plane_offset, reference_axis, obstacles, config):
    pts, n = cloud_lib.validate(
        cloud, plane_normal, plane_offset=plane_offset, reference_axis=reference_axis
    )
    obs = obj_lib.parse_obstacles(obstacles)
    off = None if plane_offset is None else np.float32(plane_offset)
    ref = None if reference_axis is None else np.asarray(reference_axis, np.float32)
    return pts, n, off, ref, obs


def _check_x(x: np.ndarray) -> np.ndarray:
    x = np.asarray(x, dtype=np.float32)
    if x.shape[-1] != 5 or x.ndim not in (1, 2):
        raise ValueError(f"x must have shape (5,) or (P, 5), got {x.shape}")
    if not np.isfinite(x).all():
        raise ValueError("x contains NaN or inf")
    if np.abs(x[..., 2]).max(initial=0) > 1.0:
        raise ValueError("x[2] (d) is larger than 1 m: give d in metres, not millimetres")
    if np.abs(x[..., [0, 1, 3, 4]]).max(initial=0) > 2 * np.pi + 1e-3:
        raise ValueError("angles in x exceed 2π: give θR, θL, γ, α in radians, not degrees")
    return x


@functools.partial(jax.jit, static_argnames=("config", "objective"))
def _evaluate_core(x, pts, n, off, ref, obs, hand, *, config, objective):
    oc = cloud_lib.prepare(pts, n, n_points=config.n_points, plane_offset=off, reference_axis=ref)
    fp = obj_lib.footprint(oc.points_plane, oc.mask, config)
    obs_p = obj_lib.obstacles_to_plane(obs, oc.R_world_plane, oc.origin_world)

    def one(xi):
        ev = obj_lib.evaluate_one(
            xi, oc.points_plane, oc.mask, oc.center_plane, oc.radius, fp, hand, config, objective, obs_p
        )
        from scoopjax.hand import T_plane_hand

        T = oc.T_world_plane @ T_plane_hand(xi, hand)
        c = ev.closure.contacts
        return EvalResult(
            fitness=ev.fitness,
            gii=ev.gii,
            area_ratio=ev.area_ratio,
            feasible=ev.feasible,
            contact_points=geometry.transform(T, c.points_h),
            contact_normals=c.normals_h @ T[:3, :3].T,
            contact_mask=c.mask,
            q=ev.closure.q,
            T_world_hand=T,
        )

    return jax.vmap(one)(x)


def evaluate(
    x: Any,
    cloud: Any,
    plane_normal: Any,
    *,
    objective: str = "fo2",
    hand: HandParams | None = None,
    config: ModelConfig | None = None,
    plane_offset: float | None = None,
    reference_axis: Any = None,
    obstacles: Any = None,
) -> EvalResult:
    """Evaluate the grasp model at one decision vector or a batch of them.

    Args:
      x: (5,) or (P, 5) decision vectors [θR, θL, d, γ, α] (rad, rad, m, rad, rad).
      cloud: (M, 3) object points in the world frame (m).
      plane_normal: (3,) sliding-plane normal in the world, out of the surface toward the object.
      objective: ``"fo1"`` (GII) or ``"fo2"`` (GII + A_scoop/A_tot).
      hand: hand dimensions (default ``HandParams()``).
      config: static model configuration (default ``ModelConfig()``).
      plane_offset: plane offset c of n·p = c (m); default: the lowest cloud point along n.
      reference_axis: (3,) world axis fixing γ = 0 (default: world x, or y if x ∥ n).
      obstacles: extra planes the fingers must not cross: (K, 4) rows [n, c] in the world (free
        side n·p ≥ c) or a list of (normal, point) pairs.

    Returns:
      :class:`EvalResult` (leading axis P when ``x`` is a batch).

    Example:
      >>> import numpy as np
      >>> rng = np.random.default_rng(0)
      >>> v = rng.normal(size=(512, 3)); v /= np.linalg.norm(v, axis=1, keepdims=True)
      >>> ball = 0.0375 * v + [0.0, 0.0, 0.0375]
      >>> r = evaluate(np.radians([-30, 30, 0, 0, 0]), ball, [0, 0, 1])
      >>> bool(r.fitness > 0), r.contact_points.shape
      (True, (10, 3))
    """
    hand = DEFAULT_HAND if hand is None else hand
    config = DEFAULT_CONFIG if config is None else config
    if objective not in obj_lib.OBJECTIVES:
        raise ValueError(f"objective must be one of {obj_lib.OBJECTIVES}, got {objective!r}")
    xs = _check_x(x)
    single = xs.ndim == 1
    pts, n, off, ref, obs = _prepare_inputs(cloud, plane_normal, plane_offset, reference_axis, obstacles, config)
    out = _evaluate_core(
        jnp.atleast_2d(xs), pts, n, off, ref, obs, hand, config=config, objective=objective
    )
    if single:
        out = jax.tree_util.tree_map(lambda a: a[0], out)
    return out
