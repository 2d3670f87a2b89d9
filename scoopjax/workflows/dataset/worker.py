"""A dataset worker process: its one-time setup (one JAX CPU device, the compilation cache, dying
with its parent) and the labelling of one shard of units.

The local engine's workers (``ProcessPoolExecutor``, "spawn") and Ray's tasks run
:func:`run_shard`; the in-process engine calls it too, so that every engine's rows are the same.

Example:
  >>> run_shard(0, [], {}, JobConfig(), setup=False)["rows"]
  []
"""

from __future__ import annotations

import os
import sys
import time
from typing import Sequence

from scoopjax.workflows.dataset.config import JobConfig
from scoopjax.workflows.dataset.label import run_unit
from scoopjax.workflows.dataset.units import Unit, resolve_source

_PROCESS_READY = False


def die_with_parent(parent_pid: int) -> None:
    """Make this process die when ``parent_pid`` (its parent) ends, however it ends.

    Linux: ``prctl(PR_SET_PDEATHSIG, SIGKILL)`` (the kernel kills the process when the thread
    that started it exits, also after a SIGKILL of the parent); elsewhere nothing is armed. Then,
    if the parent has already gone (it died before the call), the process exits at once.

    Args:
      parent_pid: the pid of the process that started this one.

    Example:
      >>> die_with_parent(os.getppid())  # armed; this process's parent is alive
    """
    if sys.platform.startswith("linux"):
        import ctypes
        import signal

        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # 1 = PR_SET_PDEATHSIG
        except (OSError, AttributeError):  # pragma: no cover - a libc without prctl
            pass
    if os.getppid() != parent_pid:
        os._exit(1)


def setup_worker(cache_dir: str | None = None, single_thread: bool = False, parent_pid: int | None = None) -> None:
    """Prepare a worker process (once): one JAX CPU device, a shared compilation cache.

    Call before the process's first JAX computation (``ProcessPoolExecutor`` initializer, first
    Ray task); later calls do nothing. ``cache_dir`` is JAX's persistent compilation cache, shared
    by the workers of one machine so that only the first compiles; it is used only when it is the
    user's alone (``scoopjax.cache.trusted_dir``: created 0700, else one warning and no cache).
    ``single_thread`` also turns XLA's intra-op thread pool off; it is off by default because the
    pool's flags change the compiled program (last-bit differences from an in-process run, and no
    shared cache entry). ``parent_pid`` (local workers) makes the process die with its parent
    (:func:`die_with_parent`) and ignore Ctrl-C (the parent stops its workers itself).

    Example:
      >>> setup_worker(None, single_thread=False)  # in a running process: keeps its devices
    """
    global _PROCESS_READY
    if parent_pid is not None:
        import signal

        die_with_parent(parent_pid)
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    if _PROCESS_READY:
        return
    _PROCESS_READY = True
    if single_thread and "intra_op_parallelism_threads" not in os.environ.get("XLA_FLAGS", ""):
        os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") +
                                   " --xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1").strip()
    import jax

    try:
        jax.config.update("jax_num_cpu_devices", 1)
    except RuntimeError:  # the backend already runs (in-process engine): keep it
        pass
    if cache_dir and not jax.config.jax_compilation_cache_dir:
        from scoopjax import cache

        folder = cache.trusted_dir(cache_dir)
        if folder is not None:
            jax.config.update("jax_compilation_cache_dir", str(folder))
            jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)


def run_shard(index: int, units: Sequence[Unit], sources: dict, cfg: JobConfig, cache_dir: str | None = None,
              setup: bool = True) -> dict:
    """Label a shard's units in this process; returns ``{"index", "rows", "rss_mib", "seconds", "pid"}``.

    ``sources`` maps object ids to a built-in name or a mesh ``(file name, bytes, scale, density,
    max_poses, coacd)``: the mesh travels with the work, so Ray nodes need no shared file system. With
    ``setup`` the process is first made a worker (:func:`setup_worker`); the in-process engine
    leaves its caller's JAX settings alone.

    Example:
      >>> out = run_shard(0, [], {}, JobConfig(), setup=False)
      >>> out["index"], out["rows"]
      (0, [])
    """
    import resource

    from scoopjax.threads import one_blas_thread

    if setup:
        setup_worker(cache_dir)
    t0 = time.perf_counter()
    rows = []
    cache: dict = {}
    # One BLAS thread in every engine: the workers are one per core, and a second BLAS thread per
    # worker only oversubscribes the cores (scoopjax.threads); the in-process engine does the
    # same, so that its rows are the workers' rows.
    with one_blas_thread():
        for u in units:
            if u.object_id not in cache:
                cache[u.object_id] = resolve_source(sources[u.object_id])
            obj, sha = cache[u.object_id]
            rows.append(run_unit(u, obj, sha, cfg, index))
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return {"index": index, "rows": rows, "rss_mib": rss, "seconds": time.perf_counter() - t0, "pid": os.getpid()}
