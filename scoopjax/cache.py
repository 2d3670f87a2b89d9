"""JAX's persistent compilation cache for the command line (host-side; the library never turns it on).

Every ``scoopjax`` command compiles the same few programs (the planner at one point count and
search config, the evaluator). With the cache on, the second process that needs a program loads
it from disk instead of compiling it again (12–75 s on 2 cores without the cache).

Where: ``$SCOOPJAX_CACHE_DIR`` when set, else ``<user cache dir>/scoopjax/jax`` (the XDG cache
folder, ``$XDG_CACHE_HOME`` or ``~/.cache``, on Linux; ``~/Library/Caches`` on macOS;
``%LOCALAPPDATA%`` on Windows). ``SCOOPJAX_CACHE_DIR=off`` (or ``0``, ``none``, ``false``)
disables it. Every program is cached (minimum compile time 0 s, minimum size 0 bytes). The
cache is bounded (``MAX_BYTES``, least recently used entries evicted), which also makes JAX take
a file lock around every read and write: processes running at the same time share it safely.
Delete the folder to clear it.

JAX's cache is looked up only after a program has been traced and lowered, and tracing the
planner costs more CPU than loading it (~20 s on a loaded 2-core VM). So the planner also goes
through :func:`aot_call` while the cache is on: the first call compiles the traced program and
stores the compiled executable (``jax.experimental.serialize_executable``) in ``<cache>/aot/``,
keyed on scoopjax's source, the JAX version, the devices and this CPU's model and instruction set,
the static configs and the argument shapes; a later process loads it instead of tracing, lowering
and hashing the program (lowering an exported StableHLO module alone took 0.7 s of a 4.3 s warm
``scoopjax plan``). Results are bit for bit those of the traced call. Any problem on this path
falls back to the ordinary call. Like JAX's own cache, the folder holds executable code: keep it
private to the user (it is created with the user's default permissions, files readable).
"""

from __future__ import annotations

import functools
import hashlib
import os
import sys
import time
from pathlib import Path
from typing import Any, Callable

ENV = "SCOOPJAX_CACHE_DIR"
"""Environment variable that moves (a folder) or disables (``off``) the cache."""
OFF = ("off", "0", "none", "false", "no", "disabled")
"""Values of :data:`ENV` that disable the cache (case-insensitive)."""
MAX_BYTES = 2 * 1024**3
"""Size bound of the cache (bytes); least recently used programs are evicted beyond it."""


def default_dir() -> Path:
    """The per-user cache folder of scoopjax's compiled programs (not created here).

    Returns:
      ``<user cache dir>/scoopjax/jax`` for this platform.

    Example:
      >>> default_dir().parts[-2:]
      ('scoopjax', 'jax')
    """
    if sys.platform == "darwin":
        base = Path.home() / "Library" / "Caches"
    elif os.name == "nt":
        base = Path(os.environ.get("LOCALAPPDATA", Path.home() / "AppData" / "Local"))
    else:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "scoopjax" / "jax"


def cache_dir(environ: dict | None = None) -> Path | None:
    """The folder the cache would use, or None when :data:`ENV` disables it.

    Args:
      environ: the environment to read (default ``os.environ``).

    Returns:
      The folder (``$SCOOPJAX_CACHE_DIR`` or :func:`default_dir`), or None.

    Example:
      >>> cache_dir({"SCOOPJAX_CACHE_DIR": "off"}) is None, str(cache_dir({"SCOOPJAX_CACHE_DIR": "/tmp/c"}))
      (True, '/tmp/c')
    """
    env = os.environ if environ is None else environ
    value = env.get(ENV)
    if value is not None and value.strip().lower() in OFF:
        return None
    if value:
        return Path(value).expanduser()
    return default_dir()


def enable(environ: dict | None = None) -> Path | None:
    """Turn JAX's persistent compilation cache on in this process (the CLI calls this first).

    Args:
      environ: the environment to read (default ``os.environ``).

    Returns:
      The cache folder, or None when disabled or when the folder cannot be created (the command
      then runs without a cache; it never fails because of one).

    Example:
      >>> enable({"SCOOPJAX_CACHE_DIR": "off"}) is None
      True
    """
    path = cache_dir(environ)
    if path is None:
        return None
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    import jax

    try:
        import filelock  # noqa: F401  (JAX locks the bounded cache with it)

        max_size = MAX_BYTES
    except ImportError:  # pragma: no cover - filelock is a dependency
        max_size = -1
    jax.config.update("jax_compilation_cache_dir", str(path))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    jax.config.update("jax_compilation_cache_max_size", max_size)
    global _AOT_DIR
    _AOT_DIR = path / "aot"
    return path


AOT_MAX_BYTES = 256 * 1024**2
"""Size bound of the stored compiled programs (``<cache>/aot/``, ≈ 5 MB per planner config);
the oldest are deleted beyond it."""
_AOT_DIR: Path | None = None
"""Folder of stored compiled programs while :func:`enable` is in effect (None: :func:`aot_call` is off)."""
_LOADED: dict[str, Any] = {}
_SOURCE_HASH: list[str] = []


def _source_hash() -> str:
    """sha256 of every Python file of the installed scoopjax package (any code change misses)."""
    if not _SOURCE_HASH:
        root = Path(__file__).resolve().parent
        h = hashlib.sha256()
        for f in sorted(root.rglob("*.py")):
            h.update(str(f.relative_to(root)).encode() + b"\0" + f.read_bytes())
        _SOURCE_HASH.append(h.hexdigest())
    return _SOURCE_HASH[0]


def aot_enabled() -> bool:
    """Whether :func:`aot_call` is on (after :func:`enable`, until the process ends).

    Callers use it to skip preparing the stored call's inputs when the cache is off.

    Example:
      >>> isinstance(aot_enabled(), bool)
      True
    """
    return _AOT_DIR is not None


def aot_call(name: str, fn: Callable, args: tuple, statics: str, out_treedef: Any) -> Any:
    """Call ``fn(*args)`` through a compiled program stored in the cache, or return None.

    Args:
      name: a label for the file name (e.g. ``"plan"``).
      fn: a traceable function of ``args`` (arrays in a pytree; no PRNG key objects) whose
        output flattens to the leaves of ``out_treedef``; its static settings are closed over.
      args: the arguments (pytree of arrays).
      statics: a string that identifies everything ``fn`` closes over (configs, objective).
      out_treedef: the pytree structure of the output.

    Returns:
      The output pytree, or None when the cache is off or anything on this path fails (the
      caller then runs its ordinary jitted call).

    Example:
      >>> import jax, jax.numpy as jnp
      >>> aot_call("f", lambda a: a + 1, (jnp.ones(2),), "", jax.tree_util.tree_structure(0)) is None  # cache off
      True
    """
    if _AOT_DIR is None:
        return None
    try:
        return _aot_call(name, fn, args, statics, out_treedef)
    except Exception:  # noqa: BLE001 - an optimisation only: never fail a plan because of it
        return None


@functools.lru_cache(maxsize=1)
def _cpu_signature() -> str:
    """This machine's CPU model and instruction-set flags (a compiled CPU program is only valid on
    a CPU with the same instructions; a cache folder may be shared across machines)."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        import platform

        return platform.machine() + platform.processor()
    keep = [ln for ln in text.splitlines() if ln.split(":")[0].strip() in ("model name", "flags", "Features")]
    return "\n".join(sorted(set(keep)))


def _write_atomic(path: Path, blob: bytes) -> None:
    """Write ``blob`` to ``path`` atomically (readable, 0644 less the umask); never fails."""
    from scoopjax import io

    try:
        with io.atomic_path(path) as tmp:
            tmp.write_bytes(blob)
    except OSError:
        pass


def _prune(folder: Path, max_bytes: int) -> None:
    """Delete the least recently modified files of ``folder`` until it holds ≤ ``max_bytes``."""
    try:
        files = sorted((f.stat().st_mtime, f.stat().st_size, f) for f in folder.iterdir() if f.is_file())
        total = sum(size for _, size, _ in files)
        for _, size, f in files:
            if total <= max_bytes:
                break
            f.unlink(missing_ok=True)
            total -= size
    except OSError:
        pass


def _aot_call(name, fn, args, statics, out_treedef):
    import jax
    import numpy as np
    from jax.experimental import serialize_executable

    leaves, in_tree = jax.tree_util.tree_flatten(args)
    # device_put, not jnp.asarray: the same dtypes and weak types, but NumPy inputs are converted on
    # the host instead of by one small compiled program each (each a cache read on a warm start).
    leaves = [v if isinstance(v, jax.Array) else jax.device_put(v) for v in leaves]
    h = hashlib.sha256()
    devs = jax.devices()
    for part in (name, statics, str(in_tree), repr([(v.shape, str(v.dtype), bool(getattr(v, "weak_type", False)))
                                                    for v in leaves]), _source_hash(),
                 jax.__version__, getattr(jax.lib, "__version__", ""), jax.default_backend(), str(len(devs)),
                 devs[0].device_kind, _cpu_signature()):
        h.update(part.encode() + b"\0")
    key = h.hexdigest()
    call = _LOADED.get(key)
    path = _AOT_DIR / f"{name}-{key[:40]}.jaxexec"
    # The compiled call's argument and result structures: flat(*leaves) -> list of leaves.
    exec_in = jax.tree_util.tree_structure((tuple(range(len(leaves))), {}))
    exec_out = jax.tree_util.tree_structure(list(range(out_treedef.num_leaves)))
    if call is None and path.exists():
        try:
            call = serialize_executable.deserialize_and_load(path.read_bytes(), exec_in, exec_out)
            out = jax.block_until_ready(call(*leaves))  # a broken executable fails here, not later
        except Exception:  # noqa: BLE001 - a damaged or foreign file: compile again
            path.unlink(missing_ok=True)
            call = None
        else:
            _LOADED[key] = call
            return jax.tree_util.tree_unflatten(out_treedef, list(out))
    if call is None:
        def flat(*lv):
            return jax.tree_util.tree_leaves(fn(*jax.tree_util.tree_unflatten(in_tree, lv)))

        # Serialised right after compiling, before it first runs (an XLA:CPU executable that has
        # run holds lazily built kernels and no longer serialises: "`LessThan` is not
        # serializable"), under a module name of its own so that it is compiled afresh rather
        # than read from JAX's cache (an executable loaded from a cache serialises into one whose
        # kernels are missing when loaded again: "Function iota_convert_fusion not found";
        # jaxlib 0.10.2). The stored bytes are loaded back and checked against the fresh call.
        blob = None
        for salt in ("", f"_{os.getpid()}_{time.time_ns()}"):
            flat.__name__ = flat.__qualname__ = f"scoopjax_{name}_{key[:16]}{salt}"
            call = jax.jit(flat).lower(*leaves).compile()
            try:
                blob, _, _ = serialize_executable.serialize(call)
            except Exception:  # noqa: BLE001 - not storable: keep the in-process call
                blob = None
            out = jax.block_until_ready(call(*leaves))
            try:
                again = serialize_executable.deserialize_and_load(blob, exec_in, exec_out)
                same = all(np.array_equal(np.asarray(a), np.asarray(b), equal_nan=True)
                           for a, b in zip(jax.block_until_ready(again(*leaves)), out))
            except Exception:  # noqa: BLE001 - the stored bytes would not load: try once afresh
                same = False
            if same:
                _write_atomic(path, blob)
                _prune(_AOT_DIR, AOT_MAX_BYTES)
            if same or blob is None:  # stored, or this backend cannot store programs at all
                break
        _LOADED[key] = call
        return jax.tree_util.tree_unflatten(out_treedef, list(out))
    out = call(*leaves)
    return jax.tree_util.tree_unflatten(out_treedef, list(out))
