"""A guard for a false negative of MJX's capsule–convex collision, used while tracing the MJX backend.

MJX (``mujoco.mjx._src.collision_convex.capsule_convex``, checked with mujoco-mjx 3.17) picks the
polytope face of least penetration, clips the capsule's segment to that face, and otherwise tries
an edge contact — which it rejects when the edge direction is within ≈ 8° of that face's normal
("prefer the face contact"). When the capsule's end lies just past the face's border (its
centre 0–1 mm beyond the box's top plane, pressing on the side face: a fingertip over the far top
edge of a box), the face contact is clipped away *and* the edge contact rejected, so no contact is
reported although the capsule penetrates the box by millimetres. C MuJoCo (GJK/EPA) reports it.
The SSG's fingertips cross exactly that region when they wrap a box, sink into it and later throw
it (the C/MJX disagreement measured in ``tests/test_sim.py``).

``patched_capsule_convex`` swaps in, for the duration of a ``with`` block (the trace of the MJX
rollout), a collider that keeps MJX's result whenever it finds a contact and otherwise adds the
contact of one sphere of the capsule's radius centred on the capsule's segment at its point
closest to the polytope's nearest edge (MJX's own sphere–convex routine). A sphere inside the
capsule can only under-, never over-report penetration, so the guard adds no false contacts.
"""

from __future__ import annotations

import contextlib
from typing import Iterator

import jax
import jax.numpy as jnp
from mujoco.mjx._src import collision_convex as _cc
from mujoco.mjx._src import collision_driver as _cd
from mujoco.mjx._src import math as _mjx_math
from mujoco.mjx._src.collision_types import GeomInfo
from mujoco.mjx._src.types import GeomType

_PAIRS = ((GeomType.CAPSULE, GeomType.BOX), (GeomType.CAPSULE, GeomType.MESH))
"""Geom-type pairs that MJX routes to ``capsule_convex``."""


def _capsule_convex_guarded(cap: GeomInfo, convex: _cc.ConvexInfo):
    """MJX's capsule–convex contacts, or one sphere contact where those are all missing (one pair)."""
    dist, pos, n = _cc._capsule_convex(cap, convex)
    axis = cap.mat[:, 2] * cap.size[1]
    a, b = cap.pos - axis, cap.pos + axis
    edges = jnp.take(convex.vert, convex.edge, axis=0).reshape(-1, 2, 3) @ convex.mat.T + convex.pos

    def closest(edge):
        p_edge, p_cap = _mjx_math.closest_segment_to_segment_points(edge[0], edge[1], a, b)
        return jnp.sum(jnp.square(p_edge - p_cap)), p_cap

    d2, p_cap = jax.vmap(closest)(edges)
    centre = p_cap[jnp.argmin(d2)]
    d_s, pos_s, n_s = _cc._sphere_convex(GeomInfo(centre, cap.mat, cap.size), convex)
    missing = jnp.all(dist >= 0) & (d_s < 0)
    dist = jnp.where(missing, jnp.array([1.0, 1.0]).at[0].set(d_s), dist)
    pos = jnp.where(missing, pos.at[0].set(pos_s), pos)
    n = jnp.where(missing, n.at[0].set(n_s), n)
    return dist, pos, jax.vmap(_mjx_math.make_frame)(n)


capsule_convex_guarded = _cc.collider(ncon=2)(_capsule_convex_guarded)
"""The guarded collider, in MJX's collision-function form (two contacts per pair, as MJX's own)."""


@contextlib.contextmanager
def patched_capsule_convex() -> Iterator[None]:
    """Route MJX's capsule–box and capsule–mesh collisions through the guarded collider.

    MJX reads its collision table while tracing, so the guard applies to everything traced inside
    the block and compiled from it; the table is restored on exit.

    Yields:
      None; the guard is active inside the ``with`` block.

    Example:
      >>> from mujoco.mjx._src import collision_driver
      >>> from mujoco.mjx._src.types import GeomType
      >>> key = (GeomType.CAPSULE, GeomType.MESH)
      >>> with patched_capsule_convex():
      ...     collision_driver._COLLISION_FUNC[key] is capsule_convex_guarded
      True
      >>> collision_driver._COLLISION_FUNC[key] is capsule_convex_guarded
      False
    """
    saved = {k: _cd._COLLISION_FUNC[k] for k in _PAIRS}
    try:
        for k in _PAIRS:
            _cd._COLLISION_FUNC[k] = capsule_convex_guarded
        yield
    finally:
        _cd._COLLISION_FUNC.update(saved)
