"""The interactive viewer: its page loads and connects in a real headless browser; sliders re-evaluate."""

from __future__ import annotations

import shutil
import socket
import subprocess
import time

import numpy as np
import pytest

viser = pytest.importorskip("viser")

from conftest import sphere_cloud  # noqa: E402

from scoopjax.cli import viewer  # noqa: E402

BROWSERS = ("chromium", "chromium-browser", "chromium-headless-shell", "google-chrome", "google-chrome-stable")
PAGE_TIMEOUT_S = 90  # a cold headless chromium on a loaded 2-core VM


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_viewer_page_connects_in_a_headless_browser():
    browser = next((b for b in map(shutil.which, BROWSERS) if b), None)
    if browser is None:
        pytest.skip("no headless chromium on this machine (.ci/run installs the Debian package when it can)")
    v = viewer.Viewer(sphere_cloud(200), viewer.example_plan(), port=_free_port())
    seen = []
    v.server.on_client_connect(lambda client: seen.append(client.client_id))
    try:
        r = subprocess.run([browser, "--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                            "--virtual-time-budget=15000", "--dump-dom", f"http://127.0.0.1:{v.server.get_port()}/"],
                           capture_output=True, text=True, timeout=PAGE_TIMEOUT_S)
        deadline = time.time() + 5
        while not seen and time.time() < deadline:
            time.sleep(0.1)
    finally:
        v.server.stop()
    assert "<html" in r.stdout.lower()
    assert seen, "the page's script never opened its websocket to the viewer"


@pytest.mark.slow
def test_slider_change_reevaluates_the_model():
    import scoopjax

    cloud = sphere_cloud(300)
    cfg = scoopjax.ModelConfig(n_points=64)
    p = scoopjax.plan(cloud, [0, 0, 1], config=cfg, search=scoopjax.SearchConfig(population_size=8, max_generations=2,
                                                                                   min_generations=2, stall_window=2))
    v = viewer.Viewer(cloud, p.to_dict(), config=cfg, start_server=False)
    x = np.asarray(p.x, np.float64) + [0.1, -0.1, 0.005, 0.3, 0.05]
    m = v.evaluate(x)
    ref = scoopjax.evaluate(x, cloud, [0, 0, 1], config=cfg)
    assert m["fitness"] == float(ref.fitness) and m["gii"] == float(ref.gii)
    assert m["grasp_found"] == (bool(ref.feasible) and float(ref.fitness) > 0 and bool(np.asarray(ref.contact_mask)[:8].any()))


# ------------------------------------------------------------------ issue 30: loopback by default

def _listeners(port: int) -> set[str]:
    """Local addresses of the sockets listening on ``port``, from the OS's socket table (/proc/net/tcp*)."""
    import ipaddress

    found = set()
    for name in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = open(name).read().splitlines()[1:]
        except OSError:
            continue
        for ln in lines:
            f = ln.split()
            addr, p = f[1].split(":")
            if int(p, 16) != port or f[3] != "0A":  # 0A: LISTEN
                continue
            raw = bytes.fromhex(addr)
            # /proc stores each 32-bit word in host (little-endian) order
            raw = b"".join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4))
            found.add(str(ipaddress.ip_address(raw)))
    if not found:
        psutil = pytest.importorskip("psutil")
        found = {c.laddr.ip for c in psutil.net_connections("inet") if c.status == "LISTEN" and c.laddr.port == port}
    return found


@pytest.mark.parametrize("host", [None, "127.0.0.2"])
def test_the_viewer_listens_on_loopback_or_the_given_host_only(host):
    kw = {} if host is None else {"host": host}
    v = viewer.Viewer(sphere_cloud(100), viewer.example_plan(), port=_free_port(), **kw)
    try:
        got = _listeners(v.server.get_port())
    finally:
        v.server.stop()
    assert got == {host or "127.0.0.1"}, got  # before: {'0.0.0.0'}, every interface


def _stub_viewer(monkeypatch) -> dict:
    """Replace ``viewer.Viewer`` by a stub with no socket (port 8123); returns the dict its keyword
    arguments land in: what the command passes and prints is the point of the tests using it."""
    seen = {}

    class Stub:
        def __init__(self, cloud, d, **kw):
            seen.update(kw)
            self.server = type("S", (), {"get_port": staticmethod(lambda: 8123)})()

        def serve_forever(self):
            pass

    monkeypatch.setattr(viewer, "Viewer", Stub)
    return seen


def test_view_host_warns_with_the_address(monkeypatch, tmp_path, capsys):
    import json

    from scoopjax import cli

    np.save(tmp_path / "ball.npy", sphere_cloud(100))
    plan = dict(viewer.example_plan(), source_file=str(tmp_path / "ball.npy"))
    (tmp_path / "p.json").write_text(json.dumps(plan))
    seen = _stub_viewer(monkeypatch)
    assert cli.main(["view", str(tmp_path / "p.json")]) == 0
    out = capsys.readouterr()
    assert seen["host"] == "127.0.0.1" and out.err == "" and "open http://localhost:8123" in out.out
    assert cli.main(["view", str(tmp_path / "p.json"), "--host", "0.0.0.0"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert seen["host"] == "0.0.0.0" and len(err) == 1
    assert err[0].startswith("scoopjax view: warning: serving on 0.0.0.0:8123") and "ssh -N -L 8123:localhost:8123" in err[0]


def test_an_oversized_plan_is_refused_before_it_is_read(tmp_path, capsys, monkeypatch):
    from scoopjax import cli, io

    p = tmp_path / "p.json"
    p.write_text('{"x": [0, 0, 0, 0, 0]}' + " " * 4096)
    monkeypatch.setenv(io.ENV_MAX_MB, "0.001")
    assert cli.main(["view", str(p)]) == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "the plan file is" in err[0] and "more than the limit" in err[0]


# ------------------------------------------------------------------ issue 28: the view and the sim panel

def test_the_page_opens_framed_on_the_object_and_the_hand():
    from scoopjax import viz

    cloud = sphere_cloud(200)
    v = viewer.Viewer(cloud, viewer.example_plan(), port=_free_port())
    try:
        cam = v.server.initial_camera
        pos, at, fov = np.asarray(cam.position), np.asarray(cam.look_at), float(cam.fov)
    finally:
        v.server.stop()
    g = viz.hand_geometry_world(v.geometry)
    pts = np.concatenate([cloud, g["scoop"], g["palm"], np.asarray(g["fingers"]).reshape(-1, 3)])
    axis = (at - pos) / np.linalg.norm(at - pos)
    rays = (pts - pos) / np.linalg.norm(pts - pos, axis=1, keepdims=True)
    half_angles = np.arccos(np.clip(rays @ axis, -1, 1))
    assert half_angles.max() <= fov / 2  # everything in view
    FILL = 0.6  # the farthest point at >= 60 % of the half field of view: a view, not a speck (before: ~2 %)
    assert half_angles.max() >= FILL * fov / 2
    n = np.asarray(v.normal) / np.linalg.norm(v.normal)
    assert float(-axis @ n) == pytest.approx(np.sin(np.radians(viewer.VIEW_ELEVATION_DEG)), abs=1e-6)


def test_any_mesh_gets_the_simulation_panel(monkeypatch, tmp_path):
    import json

    import trimesh

    from scoopjax import cli

    mug = trimesh.creation.cylinder(radius=0.04, height=0.1)  # centred on the origin: T_sim_file is not identity
    mug.export(tmp_path / "mug.stl")
    plan = dict(viewer.example_plan(), source_file=str(tmp_path / "mug.stl"))
    (tmp_path / "p.json").write_text(json.dumps(plan))
    seen = _stub_viewer(monkeypatch)
    assert cli.main(["view", str(tmp_path / "p.json")]) == 0
    assert callable(seen["scene"])  # before: None (the panel was left out for a mesh not already at z = 0)


def test_playback_is_drawn_in_the_plans_frame():
    from types import SimpleNamespace

    from scoopjax.spatial import quat_wxyz

    cloud = sphere_cloud(50)
    v = viewer.Viewer(cloud, viewer.example_plan(), start_server=False)
    R = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])  # a y-up file: the simulator's z is the file's y
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, [0.01, -0.02, 0.03]
    v.T_sim = T
    q0 = quat_wxyz(R)
    lift = 0.05
    hand0 = np.r_[T[:3, :3] @ [0.1, 0.2, 0.3] + T[:3, 3], q0]
    v.result = SimpleNamespace(
        times=np.array([0.0, 1.0]),
        hand_trajectory=np.array([hand0, hand0 + np.r_[0, 0, lift, 0, 0, 0, 0]]),
        object_trajectory=np.array([np.r_[T[:3, 3], q0], np.r_[T[:3, 3] + [0, 0, lift], q0]]))
    pos0, wxyz0, pts0 = v.playback(0)
    ATOL = 1e-12  # float64 rigid motions and back
    np.testing.assert_allclose(pts0, cloud, atol=ATOL)
    np.testing.assert_allclose(pos0, [0.1, 0.2, 0.3], atol=ATOL)
    np.testing.assert_allclose(np.abs(wxyz0), [1, 0, 0, 0], atol=ATOL)  # the hand frame is the file's frame
    pos1, _, pts1 = v.playback(1)
    up_file = R.T @ [0, 0, 1]  # lifted along the simulator's +z = the file's +y
    np.testing.assert_allclose(pts1, cloud + lift * up_file, atol=ATOL)
    np.testing.assert_allclose(pos1, np.array([0.1, 0.2, 0.3]) + lift * up_file, atol=ATOL)


def test_the_simulation_panel_runs_a_mesh_that_is_not_at_the_origin(tmp_path, monkeypatch):
    """The button builds the mesh's scene on the first click and simulates the plan moved into the
    simulator's frame: the same outcome as simulating there directly (before: no panel at all for
    a mesh whose frame is not the simulator's)."""
    import trimesh

    from scoopjax import sim
    from scoopjax.sim import mesh as mesh_lib

    monkeypatch.setenv("SCOOPJAX_CACHE_DIR", str(tmp_path / "cache"))
    box = sim.SimScene.box()
    hull = trimesh.Trimesh(box.world_vertices()).convex_hull
    shift = np.eye(4)
    shift[:3, 3] = [0.03, -0.02, -0.05]  # the file's frame: the box 5 cm below its origin, off-centre
    hull.apply_transform(shift)
    sc, T = mesh_lib.scene_from_mesh(hull, mass=box.mass, plane_normal=[0, 0, 1], cache=False)
    assert not np.allclose(T, np.eye(4))
    plan_sim = sim.box_plan(sc)
    direct = sim.simulate(plan_sim, sc)
    plan_file = mesh_lib.transform_plan(plan_sim, np.linalg.inv(T))
    cloud = trimesh.sample.sample_surface(hull, 300, seed=0)[0]
    v = viewer.Viewer(cloud, plan_file, scene=lambda: (sc, T), port=_free_port())
    try:
        v.simulate()
        assert v.result is not None and bool(v.result.success) == bool(direct.success)
        assert float(v.result.lift) == pytest.approx(float(direct.lift), abs=1e-9)
        assert ("SUCCESS" if direct.success else "FAILURE") in v.sim_status.content
        pos, _, pts = v.playback(0)
        ATOL = 1e-9  # float64 round trip through T
        np.testing.assert_allclose(pts, cloud, atol=ATOL)  # the object at rest, in the plan's frame
        np.testing.assert_allclose(pos, np.linalg.inv(T)[:3, :3] @ v.result.hand_trajectory[0][:3]
                                   + np.linalg.inv(T)[:3, 3], atol=ATOL)
    finally:
        v.server.stop()
