"""Spreading batched work over the available JAX devices (``jax.sharding``).

The planner's batched calls split their leading axis (the GA population inside :func:`plan`, the
problems of :func:`plan_batch`) over every device JAX sees, with ``jax.shard_map`` on a 1-D mesh.
Each device works on its own slice; nothing crosses devices but the slices themselves.

On a CPU machine JAX shows ONE device unless told otherwise, so set the device count once, before
the first JAX computation, to use every core::

    import os, jax
    jax.config.update("jax_num_cpu_devices", os.cpu_count())

(the ``scoopjax`` command line does this itself). Nothing here is needed on one device: the
wrappers then return the function unchanged, so results are those of a plain ``vmap``.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

import jax
import numpy as np
from jax.sharding import Mesh, PartitionSpec

AXIS = "batch"
"""Name of the mesh axis the leading dimension is split over."""


def device_count() -> int:
    """Devices a batched call is split over (all of ``jax.devices()``).

    Returns:
      The number of devices of JAX's default backend.

    Example:
      >>> device_count() >= 1
      True
    """
    return len(jax.devices())


def use_all_cpu_cores() -> int:
    """Expose one JAX CPU device per core; call before the first JAX computation.

    Returns:
      The number of devices JAX will use (unchanged when the backend is already running or the
      machine has an accelerator).

    Example:
      >>> use_all_cpu_cores() >= 1
      True
    """
    try:
        jax.config.update("jax_num_cpu_devices", os.cpu_count() or 1)
    except RuntimeError:  # the backend already started: keep what it has
        pass
    return device_count()


def split_leading(fn: Callable, size: int) -> Callable:
    """``fn(rows, *shared)`` with the leading axis (length ``size``) of every leaf of ``rows``
    split over the devices and ``shared`` passed whole to every device (else ``fn`` itself).

    ``fn`` must map ``rows`` to arrays with that same leading axis, independently per row (a
    ``vmap``-ed function). Values ``fn`` closes over are copied to every device on each call;
    passing them as ``shared`` operands instead uses arrays already on every device
    (:func:`replicate`) where they are. When there is one device, or ``size`` is not a multiple
    of the device count, ``fn`` is returned unchanged.

    Args:
      fn: the batched function of a pytree ``rows`` and any number of shared pytrees.
      size: static length of the leading axis.

    Returns:
      A function with the same signature and results.

    Example:
      >>> import jax.numpy as jnp
      >>> f = split_leading(jax.vmap(lambda v: 2.0 * v), 4)
      >>> f(jnp.arange(4.0)).tolist()
      [0.0, 2.0, 4.0, 6.0]
      >>> g = split_leading(jax.vmap(lambda v, s: s * v, in_axes=(0, None)), 4)
      >>> g(jnp.arange(4.0), jnp.asarray(3.0)).tolist()
      [0.0, 3.0, 6.0, 9.0]
    """
    n = device_count()
    if n == 1 or size % n:
        return fn
    mesh = Mesh(np.array(jax.devices()), (AXIS,))

    def split(rows, *shared):
        specs = (PartitionSpec(AXIS),) + (PartitionSpec(),) * len(shared)
        # check_vma=False: the row-wise functions close over replicated arrays (the cloud, the
        # footprint), which shard_map's varying-axis check would otherwise ask to be cast.
        return jax.shard_map(fn, mesh=mesh, in_specs=specs, out_specs=PartitionSpec(AXIS), check_vma=False)(
            rows, *shared)

    return split


def replicate(tree: Any) -> Any:
    """A copy of ``tree`` with every leaf placed on every device (one device: on that one).

    Arguments of a jitted call that spans several devices are otherwise copied to each device on
    every call (≈ 0.1 ms a leaf on the 2-core VM: a prepared problem and a hand have 26).
    Python scalars become arrays once, here.

    Args:
      tree: a pytree of arrays and scalars (e.g. a ``Problem``, a ``HandParams``).

    Returns:
      The same pytree on every device, replicated.

    Example:
      >>> import jax.numpy as jnp
      >>> r = replicate({"a": jnp.ones(3), "b": 0.5})
      >>> len(r["a"].devices()) == device_count(), float(r["b"])
      (True, 0.5)
    """
    from jax.sharding import NamedSharding

    mesh = Mesh(np.array(jax.devices()), (AXIS,))
    return jax.device_put(tree, NamedSharding(mesh, PartitionSpec()))
