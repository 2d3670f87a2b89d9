"""Shared type aliases and the one pytree-dataclass mechanism used everywhere (no logic)."""

from __future__ import annotations

import dataclasses
from typing import Any, TypeVar

import jax

Array = jax.Array
"""A JAX array."""

T = TypeVar("T")


def static_field(default: Any = dataclasses.MISSING, **kwargs: Any) -> Any:
    """A dataclass field that is part of the pytree *structure* (hashable, static under jit)."""
    return dataclasses.field(default=default, metadata={"static": True}, **kwargs)


def pytree_dataclass(cls: type[T]) -> type[T]:
    """Freeze ``cls`` as a dataclass and register it as a JAX pytree.

    Fields created with :func:`static_field` are metadata (static, hashed into the jit cache key);
    every other field is a leaf (traced).
    """
    cls = dataclasses.dataclass(frozen=True)(cls)
    data, meta = [], []
    for f in dataclasses.fields(cls):
        (meta if f.metadata.get("static", False) else data).append(f.name)
    return jax.tree_util.register_dataclass(cls, data_fields=data, meta_fields=meta)


def replace(obj: T, **changes: Any) -> T:
    """A copy of the dataclass ``obj`` with ``changes`` applied (pytrees are never mutated)."""
    return dataclasses.replace(obj, **changes)
