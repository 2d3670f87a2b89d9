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
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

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
    return path
