"""The convex decomposition's options (issue 28): the convex hull instead of CoACD, a time budget
with a fallback to the hull, progress lines, no child process left behind.

CoACD itself is replaced by small fake ``coacd`` modules put first on the child's ``PYTHONPATH``
(a slow one, a failing one, one that returns two known parts), so these tests run without it and
time only the machinery; the real CoACD's times are in ``benchmarks/results/bench_coacd.json``.
The reference hull is SciPy's Qhull (independent of trimesh's).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest
import trimesh
from scipy.spatial import ConvexHull

from scoopjax.sim import mesh as mesh_lib

BUDGET_S = 1.0
"""The budget given to the slow fake CoACD (s), far below its 60 s sleep."""
TOL_M = 1e-12
"""Vertex agreement with the reference hull (m): the same float64 numbers, selected, not computed."""


def _fake_coacd(tmp_path, body: str):
    d = tmp_path / "fake"
    d.mkdir()
    (d / "coacd.py").write_text(textwrap.dedent('''
        import time
        import numpy as np
        def set_log_level(level):
            pass
        class Mesh:
            def __init__(self, v, f):
                self.v, self.f = np.asarray(v), np.asarray(f)
        ''') + textwrap.dedent(body))
    return d


def _ring():
    """A concave ring (16 sections): not convex, so it goes to CoACD."""
    return trimesh.creation.annulus(0.03, 0.04, 0.05, sections=16)


def _children() -> list[int]:
    me, out = os.getpid(), []
    for pid in os.listdir("/proc"):
        if pid.isdigit():
            try:
                with open(f"/proc/{pid}/stat") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
                if int(fields[1]) == me and fields[0] != "Z":
                    out.append(int(pid))
            except (OSError, IndexError):
                pass
    return out


def _is_coacd_child(pid: int) -> bool:
    """Whether ``pid`` runs ``scoopjax.sim.mesh``'s CoACD child (its ``-c`` program arms PR_SET_PDEATHSIG)."""
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            return b"PR_SET_PDEATHSIG" in f.read()
    except OSError:
        return False


def _reference_hull(m) -> np.ndarray:
    v = np.asarray(m.vertices, np.float64)
    return np.unique(v[ConvexHull(v).vertices], axis=0)


def test_collision_hull_is_the_convex_hull_without_coacd(tmp_path, monkeypatch):
    monkeypatch.setenv("PYTHONPATH", str(_fake_coacd(tmp_path, "def run_coacd(*a, **k):\n    raise SystemExit(9)\n")))
    ring = _ring()
    lines = []
    parts = mesh_lib.convex_parts(ring, collision="hull", progress=lines.append, cache=False)
    assert len(parts) == 1 and lines == []  # no CoACD, nothing to report
    np.testing.assert_allclose(np.unique(parts[0], axis=0), _reference_hull(ring), atol=TOL_M)
    with pytest.raises(ValueError, match="collision 'vhacd': give one of coacd, hull"):
        mesh_lib.convex_parts(ring, collision="vhacd")
    with pytest.raises(ValueError, match="give a positive number of seconds"):
        mesh_lib.convex_parts(ring, budget_s=0.0)


def test_past_the_budget_the_hull_is_used_with_one_line_and_no_child_is_left(tmp_path, monkeypatch):
    """The issue's 312 s silent CoACD: now a line with the faces and the estimate first, and past the
    budget the child is killed and the convex hull is used, saying so."""
    monkeypatch.setenv("PYTHONPATH", str(_fake_coacd(tmp_path, "def run_coacd(*a, **k):\n    time.sleep(60)\n")))
    monkeypatch.setenv("SCOOPJAX_CACHE_DIR", str(tmp_path / "cache"))
    ring = _ring()
    lines = []
    t0 = time.monotonic()
    parts = mesh_lib.convex_parts(ring, budget_s=BUDGET_S, progress=lines.append, label="ring.obj")
    elapsed = time.monotonic() - t0
    assert elapsed < 30.0  # not the fake's 60 s (a bound on the kill, not a timing target)
    assert len(lines) == 2, lines
    assert lines[0].startswith(f"decomposing ring.obj ({len(ring.faces)} faces) into convex parts with CoACD: ~")
    assert f"budget {BUDGET_S:g} s" in lines[0]
    assert lines[1].startswith(f"CoACD passed its {BUDGET_S:g} s budget on ring.obj ({len(ring.faces)} faces); "
                               "using its convex hull")
    np.testing.assert_allclose(np.unique(parts[0], axis=0), _reference_hull(ring), atol=TOL_M)
    assert _children() == []
    assert not list((tmp_path / "cache").rglob("*.npz"))  # a fallback is not cached
    with pytest.warns(UserWarning, match="passed its 1 s budget"):  # the API without a progress callback
        mesh_lib.convex_parts(ring, budget_s=BUDGET_S, cache=False)


def test_the_child_returns_coacd_parts_and_they_are_cached(tmp_path, monkeypatch):
    body = '''
        def run_coacd(mesh, **k):
            v = mesh.v
            left, right = v[v[:, 0] <= 0.0], v[v[:, 0] >= 0.0]
            return [(left, np.zeros((0, 3), int)), (right, np.zeros((0, 3), int)), (v[:3], np.zeros((0, 3), int))]
        '''
    monkeypatch.setenv("PYTHONPATH", str(_fake_coacd(tmp_path, body)))
    monkeypatch.setenv("SCOOPJAX_CACHE_DIR", str(tmp_path / "cache"))
    ring = _ring()
    parts = mesh_lib.convex_parts(ring, budget_s=30.0)
    v = np.asarray(ring.vertices)
    assert len(parts) == 2  # the 3-vertex piece is dropped (a part needs >= 4)
    for got, half in zip(parts, (v[v[:, 0] <= 0.0], v[v[:, 0] >= 0.0]), strict=True):
        np.testing.assert_allclose(np.unique(got, axis=0), _reference_hull(trimesh.Trimesh(half)), atol=TOL_M)
    assert len(list((tmp_path / "cache" / "coacd").glob("*.npz"))) == 1
    monkeypatch.setenv("PYTHONPATH", str(tmp_path / "nowhere"))  # no CoACD at all now: the cache answers
    again = mesh_lib.convex_parts(ring, budget_s=30.0)
    assert all(np.array_equal(a, b) for a, b in zip(again, parts, strict=True))


def test_coacd_missing_or_failing_is_one_line(tmp_path, monkeypatch):
    monkeypatch.setenv("PYTHONPATH", str(_fake_coacd(tmp_path, "def run_coacd(*a, **k):\n    raise RuntimeError('bad mesh')\n")))
    with pytest.raises(ValueError, match=r"CoACD could not decompose the mesh \(RuntimeError: bad mesh\)"):
        mesh_lib.convex_parts(_ring(), budget_s=30.0, cache=False)
    (tmp_path / "fake" / "coacd.py").write_text("raise ImportError('no coacd here')\n")
    with pytest.raises(ValueError, match=r'pip install "scoopjax\[mesh\]" \(or use the convex hull: --collision hull\)'):
        mesh_lib.convex_parts(_ring(), budget_s=30.0, cache=False)
    assert _children() == []


def test_the_coacd_child_dies_with_its_parent(tmp_path):
    """SIGKILL of the process that runs the decomposition: its CoACD child goes too (PR_SET_PDEATHSIG)."""
    if not sys.platform.startswith("linux"):
        pytest.skip("PR_SET_PDEATHSIG is Linux's")
    fake = _fake_coacd(tmp_path, "def run_coacd(*a, **k):\n    time.sleep(120)\n")
    code = ("import trimesh; from scoopjax.sim import mesh as m; "
            "m.convex_parts(trimesh.creation.annulus(0.03, 0.04, 0.05, sections=16), budget_s=100.0, cache=False)")
    parent = subprocess.Popen([sys.executable, "-c", code], env={**os.environ, "PYTHONPATH": os.pathsep.join([str(fake), *os.environ.get("PYTHONPATH", "").split(os.pathsep)])})
    child = None
    try:
        deadline = time.monotonic() + 120.0
        while child is None and time.monotonic() < deadline:
            for pid in os.listdir("/proc"):
                if pid.isdigit():
                    try:
                        with open(f"/proc/{pid}/stat") as f:
                            ppid = int(f.read().rsplit(")", 1)[1].split()[1])
                    except (OSError, IndexError):
                        continue
                    if ppid == parent.pid and _is_coacd_child(int(pid)):
                        child = int(pid)
            time.sleep(0.2)
        assert child is not None, "the decomposition's CoACD child did not start"
        time.sleep(1.0)  # past the child's prctl
        parent.send_signal(signal.SIGKILL)
        parent.wait()
        gone_by = time.monotonic() + 10.0
        while time.monotonic() < gone_by and os.path.exists(f"/proc/{child}"):
            with open(f"/proc/{child}/stat") as f:
                if f.read().rsplit(")", 1)[1].split()[0] == "Z":
                    break
            time.sleep(0.1)
        alive = os.path.exists(f"/proc/{child}")
        if alive:
            with open(f"/proc/{child}/stat") as f:
                alive = f.read().rsplit(")", 1)[1].split()[0] != "Z"
        assert not alive, "the CoACD child outlived its parent"
    finally:
        if parent.poll() is None:
            parent.kill()
        if child is not None and os.path.exists(f"/proc/{child}"):
            try:
                os.kill(child, signal.SIGKILL)
            except ProcessLookupError:
                pass


def test_the_estimate_grows_with_faces_and_open_meshes_are_slow():
    assert 1.0 <= mesh_lib.coacd_estimate_s(256) <= mesh_lib.coacd_estimate_s(2000)
    assert mesh_lib.coacd_estimate_s(900, watertight=False) > mesh_lib.COACD_BUDGET_S
