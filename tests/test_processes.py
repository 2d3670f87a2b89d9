"""Issue 28: ``scoopjax dataset`` leaves no process behind, whether its parent is killed (SIGKILL),
stopped (SIGTERM) or interrupted (Ctrl-C, SIGINT).

Each test starts a real 2-worker run in its own session, waits until both workers exist, signals
the parent and checks, in the OS's process table, that every process the run started is gone.
Before the fix the workers (1 GB each) and multiprocessing's resource tracker outlived the parent.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

psutil = pytest.importorskip("psutil")
pytest.importorskip("pyarrow")

from scoopjax.cli import dataset as dataset_cli  # noqa: E402
from scoopjax.workflows import dataset  # noqa: E402
from scoopjax.workflows.dataset import engines  # noqa: E402

START_TIMEOUT_S = 300  # two spawned workers import JAX and scoopjax on a loaded 2-core machine
GONE_TIMEOUT_S = 30  # the kernel's parent-death signal is immediate; the pool's shutdown joins for 5 s
RAY_GONE_TIMEOUT_S = 150  # after a SIGKILL, Ray's dashboard and runtime-env agents notice their raylet is gone
# and exit by themselves (47-60 s measured on the 2-core VM); raylet and GCS share the driver's fate at once
TINY = ["--points", "64", "--population", "8", "--generations", "1", "--min-generations", "1",
        "--perception", "none", "--no-sim", "--quiet"]


def _alive(p) -> bool:
    try:
        return p.is_running() and p.status() != psutil.STATUS_ZOMBIE
    except psutil.Error:
        return False


def _start(tmp_path):
    """A 2-worker run with more shards than it can finish before the test signals it."""
    cmd = [sys.executable, "-m", "scoopjax.cli", "dataset", "apple", "--out", str(tmp_path / "ds"), "--kinds", "table",
           "--seeds", "8", "--shard-size", "1", "--workers", "2", "--cache-dir", str(tmp_path / "cache"), *TINY]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.monotonic() + START_TIMEOUT_S
    workers = []
    while time.monotonic() < deadline and proc.poll() is None:
        kids = [c for c in psutil.Process(proc.pid).children(recursive=True) if _alive(c)]
        workers = [c for c in kids if "spawn_main" in " ".join(_cmdline(c))]
        if len(workers) == 2:
            time.sleep(1.0)  # past the workers' initializer (the parent-death signal is armed there)
            return proc, [c for c in psutil.Process(proc.pid).children(recursive=True) if _alive(c)]
        time.sleep(0.3)
    _cleanup(proc, [])
    pytest.fail(f"the run did not start 2 workers in {START_TIMEOUT_S} s (rc {proc.poll()}): {proc.stderr.read()[-500:]}")


def _cmdline(p) -> list[str]:
    try:
        return p.cmdline()
    except psutil.Error:
        return []


def _wait_gone(procs, timeout_s: float = GONE_TIMEOUT_S) -> list:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        left = [p for p in procs if _alive(p)]
        if not left:
            return []
        time.sleep(0.2)
    return [p for p in procs if _alive(p)]


def _cleanup(proc, procs) -> None:
    """Kill what this test started, by pid (a failed test must not leave its 1 GB workers)."""
    for p in [*procs, psutil.Process(proc.pid) if proc.poll() is None else None]:
        if p is not None and _alive(p):
            try:
                p.kill()
            except psutil.Error:
                pass
    if proc.poll() is None:
        proc.wait(timeout=30)


def test_no_child_survives_a_killed_parent(tmp_path):
    proc, kids = _start(tmp_path)
    try:
        assert len(kids) >= 2
        proc.kill()  # SIGKILL: no handler runs; only the kernel's parent-death signal can stop the workers
        proc.wait(timeout=30)
        left = _wait_gone(kids)
        assert not left, f"survived the parent: {[(p.pid, ' '.join(_cmdline(p))[:80]) for p in left]}"
    finally:
        _cleanup(proc, kids)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_sigterm_and_sigint_stop_every_child(tmp_path, sig):
    proc, kids = _start(tmp_path)
    try:
        proc.send_signal(sig)
        rc = proc.wait(timeout=60)
        err = proc.stderr.read().strip().splitlines()
        assert rc == dataset_cli.EXIT_SIGNAL + int(sig), err[-5:]
        assert err and err[-1].startswith(f"scoopjax dataset: stopped by {sig.name}; every worker stopped")
        assert not any("Traceback" in ln for ln in err), err  # the workers ignore Ctrl-C: no traceback each
        left = _wait_gone(kids)
        assert not left, f"survived {sig.name}: {[(p.pid, ' '.join(_cmdline(p))[:80]) for p in left]}"
    finally:
        _cleanup(proc, kids)


def test_ray_note_for_a_cluster_beyond_this_machine(capsys):
    engines._RAY_NOTED.clear()
    engines._ray_note("127.0.0.1:6379")
    assert capsys.readouterr().err == ""
    engines._ray_note("local")  # the Ray it starts listens on every interface: said once too
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "listens on every network interface" in err[0]
    engines._ray_note("10.1.2.3:6379")
    engines._ray_note("10.1.2.3:6379")  # once
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Ray runs any code that a client of the cluster sends it" in err[0]
    assert "10.1.2.3:6379" in err[0] and "docs.ray.io/en/latest/ray-security" in err[0]


def test_the_workers_cache_is_the_users_not_the_output_folder(tmp_path, monkeypatch):
    monkeypatch.setenv("SCOOPJAX_CACHE_DIR", str(tmp_path / "mine"))
    assert dataset.default_cache_dir() == str((tmp_path / "mine").resolve())
    monkeypatch.setenv("SCOOPJAX_CACHE_DIR", "off")
    assert dataset.default_cache_dir() is None
    assert dataset.default_cache_dir(tmp_path / "given") == str(tmp_path / "given")


@pytest.mark.slow  # a local Ray starts in ~10-30 s on 2 cores
@pytest.mark.parametrize("how", ["SIGKILL", "SIGTERM", "SIGINT"])
def test_no_ray_helper_survives_the_parent(tmp_path, how):
    pytest.importorskip("ray")
    cmd = [sys.executable, "-m", "scoopjax.cli", "dataset", "apple", "--out", str(tmp_path / "ds"), "--kinds", "table",
           "--seeds", "8", "--shard-size", "1", "--ray", "local", "--cache-dir", str(tmp_path / "cache"), *TINY]
    env = dict(os.environ, RAY_USAGE_STATS_ENABLED="0")
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True,
                            env=env)
    kids: list = []
    try:
        deadline = time.monotonic() + START_TIMEOUT_S
        while time.monotonic() < deadline and proc.poll() is None:  # Ray's own processes and a running task
            kids = [c for c in psutil.Process(proc.pid).children(recursive=True) if _alive(c)]
            if any("raylet" in " ".join(_cmdline(c)) for c in kids) and \
                    any("run_shard" in " ".join(_cmdline(c)) for c in kids):  # Ray names a busy worker ray::run_shard
                break
            time.sleep(0.5)
        assert kids and proc.poll() is None, f"Ray did not start (rc {proc.poll()})"
        time.sleep(2.0)
        kids = [c for c in psutil.Process(proc.pid).children(recursive=True) if _alive(c)]
        sig = getattr(signal, how)
        proc.send_signal(sig)
        rc = proc.wait(timeout=120)
        if how != "SIGKILL":  # handled: Ray's tasks cancelled and the Ray started here shut down
            assert rc == dataset_cli.EXIT_SIGNAL + int(sig), proc.stderr.read()[-1000:]
        t0 = time.monotonic()
        left = _wait_gone(kids, RAY_GONE_TIMEOUT_S)
        print(f"Ray's {len(kids)} processes gone {time.monotonic() - t0:.1f} s after the parent's {how}")
        assert not left, f"survived {how}: {[(p.pid, ' '.join(_cmdline(p))[:80]) for p in left]}"
    finally:
        _cleanup(proc, kids)
