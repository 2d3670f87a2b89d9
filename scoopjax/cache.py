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
falls back to the ordinary call.

Security: like JAX's own cache, these folders hold executable code (loading a stored program runs
it, and the file format embeds pickled data), so they must be the user's alone, as ssh treats its
keys. Every folder scoopjax creates here (the cache, ``aot/``, CoACD's ``coacd/``, and missing
parents) is created mode 0700. A stored program is loaded only when the file, its folder and the
cache folder are owned by the current user and not writable by group or others
(:func:`unsafe_reason`); otherwise it is ignored with one warning line on stderr and compiled
again (and nothing is stored in a folder that fails the check). :func:`enable` turns JAX's cache
on only for a folder that passes the same check, with every file in it passing too; else it
warns once and the command runs without a cache. So a shared ``$SCOOPJAX_CACHE_DIR``, a
group-writable home or a planted file is never executed.

Library users: the API (``scoopjax.plan``, ``evaluate``, ...) never turns the cache on by itself;
call :func:`enable` once at the start of a program (``import scoopjax.cache;
scoopjax.cache.enable()``) to get the command line's warm starts (a second process loads the
planner in ~1–2 s instead of compiling it for 12–75 s).
"""

from __future__ import annotations

import functools
import hashlib
import os
import stat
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


def coacd_dir(environ: dict | None = None, create: bool = True) -> Path:
    """The folder of CoACD's cached convex decompositions: ``<cache>/coacd``, created 0700 if missing.

    ``$SCOOPJAX_CACHE_DIR/coacd`` when that variable names a folder, else ``default_dir()/coacd``
    (also when the compile cache is off: a decomposition takes seconds to minutes). Its files are
    NumPy arrays read without pickle (data, not code), but the folder is private like the others.

    Args:
      environ: the environment to read (default ``os.environ``).
      create: create the folder (and missing parents) with mode 0700 when it does not exist; a
        failure is left to the writer (``scoopjax.sim.mesh`` then decomposes without caching).

    Example:
      >>> str(coacd_dir({"SCOOPJAX_CACHE_DIR": "/tmp/c"}, create=False))
      '/tmp/c/coacd'
    """
    path = (cache_dir(environ) or default_dir()) / "coacd"
    if create and not path.is_dir():
        try:
            private_dir(path)
        except OSError:
            pass
    return path


_WARNED: set[str] = set()


def warn(msg: str) -> None:
    """Print ``scoopjax: warning: MSG`` on stderr once per process and message.

    Example:
      >>> import contextlib, io
      >>> with contextlib.redirect_stderr(io.StringIO()) as e:
      ...     warn("x"); warn("x")
      >>> e.getvalue().splitlines()
      ['scoopjax: warning: x']
    """
    if msg not in _WARNED:
        _WARNED.add(msg)
        print(f"scoopjax: warning: {msg}", file=sys.stderr, flush=True)


def unsafe_reason(path: str | os.PathLike) -> str | None:
    """Why a cache file or folder must not be trusted, or None when it is the user's alone.

    Trusted: owned by the current user and not writable by group or others (the rule ssh applies
    to its keys). On Windows (no POSIX owners) only the write bits are checked.

    Args:
      path: a file or folder.

    Returns:
      None, or a short reason (``"owned by uid 1001, not by you (uid 1000)"``,
      ``"writable by group and others (mode 0777)"``, ``"cannot be checked (...)"``).

    Example:
      >>> import tempfile
      >>> d = tempfile.mkdtemp(); os.chmod(d, 0o700)
      >>> unsafe_reason(d) is None
      True
      >>> os.chmod(d, 0o770); unsafe_reason(d)
      'writable by group (mode 0770)'
      >>> os.rmdir(d)
    """
    try:
        st = os.stat(path)
    except OSError as e:
        return f"cannot be checked ({e.strerror or e})"
    uid = os.getuid() if hasattr(os, "getuid") else None
    if uid is not None and st.st_uid != uid:
        return f"owned by uid {st.st_uid}, not by you (uid {uid})"
    w = st.st_mode & 0o022
    if w:
        who = {0o020: "group", 0o002: "others", 0o022: "group and others"}[w]
        return f"writable by {who} (mode {stat.S_IMODE(st.st_mode):04o})"
    return None


def private_dir(path: str | os.PathLike) -> Path:
    """Create a folder (and its missing parents) with mode 0700; an existing one is left as it is.

    Args:
      path: the folder.

    Returns:
      The folder's path.

    Raises:
      OSError: it cannot be created.

    Example:
      >>> import tempfile
      >>> with tempfile.TemporaryDirectory() as t:
      ...     d = private_dir(Path(t) / "a" / "b")
      ...     oct(stat.S_IMODE(d.stat().st_mode)), oct(stat.S_IMODE(d.parent.stat().st_mode))
      ('0o700', '0o700')
    """
    p = Path(path).expanduser()
    missing = []
    q = p
    while not q.exists():
        missing.append(q)
        if q.parent == q:
            break
        q = q.parent
    for d in reversed(missing):
        try:
            d.mkdir(mode=0o700)
        except FileExistsError:  # made meanwhile by another process
            continue
        os.chmod(d, 0o700)  # whatever the umask
    if not p.is_dir():
        raise NotADirectoryError(f"{p}: not a folder")
    return p


def trusted_dir(path: str | os.PathLike, what: str = "compile cache", check_files: bool = True) -> Path | None:
    """A cache folder created 0700 if missing, or None (with one warning line) when it cannot be trusted.

    Args:
      path: the folder.
      what: its name in the warning.
      check_files: also require every file directly in it to pass :func:`unsafe_reason` (JAX's
        cache loads them without asking).

    Returns:
      The folder, or None when it cannot be created, or it or one of its files is another
      user's or writable by group or others.

    Example:
      >>> import tempfile
      >>> with tempfile.TemporaryDirectory() as t:
      ...     trusted_dir(Path(t) / "c") == Path(t) / "c"
      True
    """
    try:
        p = private_dir(path)
    except OSError as e:
        warn(f"cannot create the {what} {path} ({getattr(e, 'strerror', None) or e}); running without it")
        return None
    r = unsafe_reason(p)
    clause = None if r is None else f"{p} is {r}"
    if clause is None and check_files:
        try:
            for f in p.iterdir():
                if f.is_file() and (r := unsafe_reason(f)) is not None:
                    clause = f"{f} is {r}"
                    break
        except OSError as e:
            clause = f"{p} cannot be listed ({e.strerror or e})"
    if clause is not None:
        warn(f"not using the {what}: {clause}; it holds programs that are executed, so it must be yours alone "
             f"(chmod -R go-w {p}, or delete it)")
        return None
    return p


def enable(environ: dict | None = None) -> Path | None:
    """Turn JAX's persistent compilation cache on in this process (the CLI calls this first).

    Args:
      environ: the environment to read (default ``os.environ``).

    The folder (and ``aot/``, ``coacd/``) is created mode 0700; a folder that is another user's,
    or writable by group or others, or that holds such a file, is not used (one warning line).

    Returns:
      The cache folder, or None when disabled or when the folder cannot be created or trusted
      (the command then runs without a cache; it never fails because of one).

    Example:
      >>> enable({"SCOOPJAX_CACHE_DIR": "off"}) is None
      True
    """
    global _AOT_DIR
    path = cache_dir(environ)
    if path is not None:
        path = trusted_dir(path)
    if path is None:  # off, or not trusted: no stored program is loaded from here on (an earlier enable() included)
        _AOT_DIR = None
        return None
    for sub in ("aot", "coacd"):
        try:
            private_dir(path / sub)
        except OSError:
            pass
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


_MAGIC = b"SJXE1"
"""First bytes of a stored program; the next byte is its device count (then JAX's serialised bytes)."""


def _n_devices(compiled) -> int:
    """How many devices a compiled call runs on (from its input shardings; 1 without inputs)."""
    import jax

    devs = {d for sh in jax.tree_util.tree_leaves(compiled.input_shardings) for d in sh.device_set}
    return max(1, len(devs))


def _load_stored(blob: bytes, exec_in, exec_out):
    """Load a stored program on the devices it was compiled for (a single-device program must not be
    loaded onto all of them: with several CPU devices it would expect one shard per device)."""
    import jax
    from jax.experimental import serialize_executable

    if not blob.startswith(_MAGIC) or len(blob) <= len(_MAGIC) + 1:
        raise ValueError("not a scoopjax stored program")
    n = blob[len(_MAGIC)]
    return serialize_executable.deserialize_and_load(blob[len(_MAGIC) + 1:], exec_in, exec_out,
                                                     execution_devices=jax.devices()[:n])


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
    if not _AOT_DIR.is_dir():
        try:
            private_dir(_AOT_DIR)
        except OSError:
            pass
    folder_reason = None
    for d in (_AOT_DIR, _AOT_DIR.parent):
        if folder_reason is None and (r := unsafe_reason(d)) is not None:
            folder_reason = f"{d} is {r}"
    reason = None
    if call is None and path.exists():
        r = unsafe_reason(path)
        reason = folder_reason or (None if r is None else f"it is {r}")
        if reason is not None:
            warn(f"ignoring the stored program {path}: {reason}; compiling instead (delete it, or chmod go-w)")
    if call is None and path.exists() and reason is None:
        try:
            call = _load_stored(path.read_bytes(), exec_in, exec_out)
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
                blob = _MAGIC + bytes([_n_devices(call)]) + blob
            except Exception:  # noqa: BLE001 - not storable: keep the in-process call
                blob = None
            out = jax.block_until_ready(call(*leaves))
            try:
                again = _load_stored(blob, exec_in, exec_out)
                same = all(np.array_equal(np.asarray(a), np.asarray(b), equal_nan=True)
                           for a, b in zip(jax.block_until_ready(again(*leaves)), out, strict=True))
            except Exception:  # noqa: BLE001 - the stored bytes would not load: try once afresh
                same = False
            if same and folder_reason is None:  # never store into a folder that others may write
                _write_atomic(path, blob)
                _prune(_AOT_DIR, AOT_MAX_BYTES)
            if same or blob is None:  # stored, or this backend cannot store programs at all
                break
        _LOADED[key] = call
        return jax.tree_util.tree_unflatten(out_treedef, list(out))
    out = call(*leaves)
    return jax.tree_util.tree_unflatten(out_treedef, list(out))
