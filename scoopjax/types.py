"""Shared type aliases and the one pytree-dataclass mechanism used everywhere (no logic)."""

from __future__ import annotations

import dataclasses
from typing import Any, TypeVar

import jax
import numpy as np

Array = jax.Array
"""A JAX array."""

T = TypeVar("T")


def static_field(default: Any = dataclasses.MISSING, **kwargs: Any) -> Any:
    """A dataclass field that is part of the pytree *structure* (hashable, static under jit).

    Args:
      default: the field's default value (must be hashable; omit for a required field).
      **kwargs: passed on to ``dataclasses.field`` (for example ``default_factory``).

    Returns:
      A ``dataclasses.Field`` marked ``metadata={"static": True}``, which :func:`pytree_dataclass`
      turns into pytree metadata instead of a leaf.

    Example:
      >>> f = static_field(4)
      >>> f.default, f.metadata["static"]
      (4, True)
    """
    return dataclasses.field(default=default, metadata={"static": True}, **kwargs)


def pytree_dataclass(cls: type[T]) -> type[T]:
    """Freeze ``cls`` as a dataclass and register it as a JAX pytree.

    Fields created with :func:`static_field` are metadata (static, hashed into the jit cache key);
    every other field is a leaf (traced).

    Args:
      cls: a class with annotated fields, as for ``dataclasses.dataclass``.

    Returns:
      The same class as a frozen dataclass registered with ``jax.tree_util.register_dataclass``.

    Example:
      >>> import jax, jax.numpy as jnp
      >>> @pytree_dataclass
      ... class Finger:
      ...     length: jax.Array
      ...     n_links: int = static_field(4)
      >>> f = Finger(length=jnp.asarray(0.25))
      >>> jax.tree_util.tree_leaves(f), f.n_links
      ([Array(0.25, dtype=float32, weak_type=True)], 4)
      >>> float(jax.jit(lambda f: f.length * f.n_links)(f))
      1.0
    """
    cls = dataclasses.dataclass(frozen=True)(cls)
    data, meta = [], []
    for f in dataclasses.fields(cls):
        (meta if f.metadata.get("static", False) else data).append(f.name)
    return jax.tree_util.register_dataclass(cls, data_fields=data, meta_fields=meta)


def replace(obj: T, **changes: Any) -> T:
    """A copy of the dataclass ``obj`` with ``changes`` applied (pytrees are never mutated).

    Args:
      obj: a dataclass instance (frozen pytree dataclasses included).
      **changes: new values of fields, by name.

    Returns:
      A new instance of ``type(obj)``; ``obj`` itself is unchanged.

    Example:
      >>> from scoopjax.model.hand import HandParams
      >>> h = HandParams()
      >>> replace(h, finger_radius=0.01).finger_radius, h.finger_radius
      (0.01, 0.008)
    """
    return dataclasses.replace(obj, **changes)


def batch_length(leaf: Any, single_ndim: int, what: str) -> int:
    """The batch length of a result whose ``leaf`` has ``single_ndim`` dimensions for one item.

    Raises:
      TypeError: the result is a single item (nothing to index).

    Example:
      >>> batch_length(np.zeros((3, 5)), 1, "Plan")
      3
    """
    shape = np.shape(leaf)
    if len(shape) <= single_ndim:
        raise TypeError(f"a single {what} has no length and cannot be indexed "
                        "(plan_batch and a (P, 5) evaluate return batches)")
    return int(shape[0])
