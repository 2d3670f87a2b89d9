"""Command line and file formats: a round trip through every reader, clear errors, the demo."""

from __future__ import annotations

import argparse
import itertools
import json
import warnings
from importlib import resources

import numpy as np
import pytest
import trimesh
from conftest import box_cloud

from scoopjax import cli, io
from scoopjax.cli import format as cli_format
from scoopjax.cli import options

PTS = box_cloud(300, (0.05, 0.07, 0.04))
ATOL_TXT = 1e-6  # text formats store ~8 significant digits


def _write(path, fmt):
    if fmt == "npy":
        np.save(path, PTS)
    elif fmt in ("xyz", "txt"):
        np.savetxt(path, PTS, fmt="%.9f")
    elif fmt == "pcd":
        head = "\n".join(["# .PCD v0.7", "VERSION 0.7", "FIELDS x y z", "SIZE 4 4 4", "TYPE F F F", "COUNT 1 1 1",
                          f"WIDTH {len(PTS)}", "HEIGHT 1", "VIEWPOINT 0 0 0 1 0 0 0", f"POINTS {len(PTS)}", "DATA ascii"])
        path.write_text(head + "\n" + "\n".join(" ".join(f"{v:.9f}" for v in p) for p in PTS) + "\n")
    elif fmt == "pcd-binary":
        head = "\n".join(["VERSION 0.7", "FIELDS x y z", "SIZE 4 4 4", "TYPE F F F", "COUNT 1 1 1",
                          f"WIDTH {len(PTS)}", "HEIGHT 1", f"POINTS {len(PTS)}", "DATA binary"]) + "\n"
        path.write_bytes(head.encode() + PTS.astype("<f4").tobytes())
    elif fmt == "ply":
        trimesh.PointCloud(PTS).export(path)
    return path


@pytest.mark.parametrize("fmt", ["npy", "xyz", "txt", "pcd", "pcd-binary", "ply"])
def test_cloud_formats_round_trip(tmp_path, fmt):
    suffix = fmt.split("-")[0]
    p = _write(tmp_path / f"cloud.{suffix}", fmt)
    pts = io.load_points(p)
    np.testing.assert_allclose(pts, PTS, atol=1e-6 if fmt in ("npy", "ply", "pcd-binary") else ATOL_TXT, rtol=1e-6)


@pytest.mark.parametrize("suffix", ["obj", "stl", "ply"])
def test_meshes_are_sampled_on_their_surface(tmp_path, suffix):
    box = trimesh.creation.box(extents=(0.05, 0.07, 0.04))
    p = tmp_path / f"mesh.{suffix}"
    box.export(p)
    pts = io.load_points(p, n_samples=500)
    assert pts.shape == (500, 3)
    d = np.abs(np.abs(pts) - np.array([0.025, 0.035, 0.02])).min(axis=1)
    assert d.max() < 1e-6  # every sample lies on a face


@pytest.mark.parametrize("content, message", [("", "the file is empty"), ("1 2\n3 4\n", "line 1 is not three numbers")])
def test_bad_files_get_clear_errors(tmp_path, content, message):
    p = tmp_path / "bad.xyz"
    p.write_text(content)
    with pytest.raises(ValueError, match=message):
        io.load_points(p)
    with pytest.raises(ValueError, match="no such file"):
        io.load_points(tmp_path / "missing.ply")
    with pytest.raises(ValueError, match="unsupported"):
        io.load_points(_write(tmp_path / "c.npy", "npy").rename(tmp_path / "c.foo"))


def test_cli_plan_writes_json_and_png(tmp_path, capsys):
    p = _write(tmp_path / "cloud.npy", "npy")
    rc = cli.main(["plan", str(p), "--plane-normal", "0", "0", "1", "--json", str(tmp_path / "plan.json"),
                   "--png", str(tmp_path / "plan.png"), "--d-range", "0", "30"])
    assert rc == (cli.EXIT_OK if json.loads((tmp_path / "plan.json").read_text())["grasp_found"] else cli.EXIT_NO_GRASP)
    d = json.loads((tmp_path / "plan.json").read_text())
    assert 0.0 <= d["d_mm"] <= 30.0 + 1e-3 and len(d["x"]) == 5
    assert (tmp_path / "plan.png").stat().st_size > 10_000
    out = capsys.readouterr().out
    assert "deg" in out and "mm" in out


def test_cli_reports_invalid_input_without_a_traceback(tmp_path, capsys):
    p = tmp_path / "mm.npy"
    np.save(p, PTS * 1000)
    assert cli.main(["plan", str(p), "--plane-normal", "0", "0", "1"]) == 1
    assert "millimetres" in capsys.readouterr().err
    assert cli.main(["plan", str(tmp_path / "cloud.npy"), "--plane-normal", "0", "0", "0"]) == 1


def test_write_json_is_atomic_and_leaves_no_temporary(tmp_path):
    io.write_json(tmp_path / "a.json", {"x": 1})
    io.write_json(tmp_path / "a.json", {"x": 2})
    assert json.loads((tmp_path / "a.json").read_text()) == {"x": 2}
    assert [f.name for f in tmp_path.iterdir()] == ["a.json"]


def test_models_ship_inside_the_installed_package():
    files = {f.name for f in resources.files("scoopjax.models").iterdir()}
    assert "ssg_hand.xml" in files


def test_cli_simulate_runs_a_plan_json_in_mujoco(tmp_path, capsys):
    import jax

    from scoopjax.data import synthetic as scene

    cloud = scene.sample_cloud(jax.random.key(0), "gelatin_box", 512)
    np.save(tmp_path / "g.npy", cloud)
    assert cli.main(["plan", str(tmp_path / "g.npy"), "--plane-normal", "0", "0", "1", "--json", str(tmp_path / "p.json")]) == 0
    rc = cli.main(["simulate", str(tmp_path / "p.json"), "--object", "gelatin_box"])
    out = capsys.readouterr().out
    assert rc in (cli.EXIT_OK, cli.EXIT_SIM_FAILED) and ("SUCCESS" in out or "FAILURE" in out)
    assert (rc == 0) == ("SUCCESS" in out)
    assert cli.main(["simulate", str(tmp_path / "missing.json"), "--object", "gelatin_box"]) == 1


def test_cli_grasp_plans_on_each_touched_plane(tmp_path, capsys):
    """A gelatin box against a wall: both the table and the wall are candidates; the best is written."""
    out = tmp_path / "g.json"
    rc = cli.main(["grasp", "wall:gelatin_box", "--json", str(out), "--png", str(tmp_path / "g.png")])
    assert rc == (cli.EXIT_OK if json.loads(out.read_text())["grasp_found"] else cli.EXIT_NO_GRASP)
    text = capsys.readouterr().out
    assert "(table," in text and "(wall," in text
    d = json.loads(out.read_text())
    assert d["sliding_plane"] in ("table", "wall") and (tmp_path / "g.png").stat().st_size > 0
    assert abs(np.linalg.norm(d["sliding_plane_normal"]) - 1.0) < 1e-6
    assert cli.main(["grasp", "wall:gelatin_box", "--plane", "box_floor"]) == 1
    assert "no candidate plane of kind 'box_floor'" in capsys.readouterr().err


# ------------------------------------------------------------------------------------------------
# Issue 18: honest exit codes, readers that name the file, the options, robot output.
# ------------------------------------------------------------------------------------------------

TINY = ["--points", "64", "--population", "8", "--generations", "2"]
"""Tiny planning settings shared by the CLI tests that plan (one compile for all of them, and the
same static configs as tests/test_planner.py's top-k test)."""
ATOL_POSE = 1e-6  # quaternion -> matrix round trip in float64


def _one_error_line(err: str, name: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, lines
    assert name in lines[0] and "Traceback" not in err and "Warning" not in err
    return lines[0]


def _quat_to_matrix(q):
    """The independent reference: SciPy's rotation of a (w, x, y, z) quaternion."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_quat(np.asarray(q, np.float64), scalar_first=True).as_matrix()


def _lzf_compress(data: bytes) -> bytes:
    """A greedy LZF encoder (literal runs and back references), the test's own reference."""
    out, lit, i = bytearray(), bytearray(), 0

    def flush():
        while lit:
            chunk = lit[:32]
            out.append(len(chunk) - 1)
            out.extend(chunk)
            del lit[:32]

    while i < len(data):
        best_len, best_off = 0, 0
        for off in range(1, min(i, 8191) + 1):
            k = 0
            while i + k < len(data) and k < 264 and data[i - off + k] == data[i + k]:
                k += 1
            if k > best_len:
                best_len, best_off = k, off
        if best_len >= 3:
            flush()
            n, o = best_len - 2, best_off - 1
            if n < 7:
                out.append((n << 5) | (o >> 8))
            else:
                out.append((7 << 5) | (o >> 8))
                out.append(n - 7)
            out.append(o & 0xFF)
            i += best_len
        else:
            lit.append(data[i])
            i += 1
    flush()
    return bytes(out)


def test_pcd_binary_compressed_as_pcl_writes_it(tmp_path):
    """Field-major LZF block with an extra rgb field and NaN (invalid) pixels, as PCL/Open3D write it."""
    pts = PTS[:40].astype("<f4")
    pts[5] = np.nan  # an invalid pixel of an organised cloud
    rgb = np.arange(40, dtype="<f4")
    raw = pts[:, 0].tobytes() + pts[:, 1].tobytes() + pts[:, 2].tobytes() + rgb.tobytes()
    comp = _lzf_compress(raw)
    assert len(comp) < len(raw)  # back references were used
    head = "\n".join(["# .PCD v0.7 - Point Cloud Data file format", "VERSION 0.7", "FIELDS x y z rgb", "SIZE 4 4 4 4",
                      "TYPE F F F F", "COUNT 1 1 1 1", "WIDTH 40", "HEIGHT 1", "VIEWPOINT 0 0 0 1 0 0 0", "POINTS 40",
                      "DATA binary_compressed"]) + "\n"
    path = tmp_path / "c.pcd"
    path.write_bytes(head.encode() + len(comp).to_bytes(4, "little") + len(raw).to_bytes(4, "little") + comp)
    got = io.load_points(path)
    want = np.delete(pts, 5, axis=0).astype(np.float64)
    np.testing.assert_array_equal(got, want)
    path.write_bytes(head.encode() + len(comp).to_bytes(4, "little") + len(raw).to_bytes(4, "little") + comp[:-9])
    with pytest.raises(ValueError, match=r"c\.pcd: PCD binary_compressed data is corrupt"):
        io.load_points(path)


@pytest.mark.parametrize("name, content, message", [
    ("empty.ply", b"", "the file is empty"),
    ("text.ply", b"hello world\n", "not a readable PLY file"),
    ("noise.ply", bytes(range(256)) * 3, "not a readable PLY file"),
    ("blank.xyz", b"\n  \n# only a comment\n", "holds no points"),
    ("short.csv", b"x,y,z\n1,2\n", "line 1 is not three numbers"),
    ("nodata.pcd", b"VERSION 0.7\nFIELDS x y z\n", "not a PCD file"),
])
def test_every_bad_file_is_one_line_naming_it(tmp_path, name, content, message):
    path = tmp_path / name
    path.write_bytes(content)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no reader warning may escape
        with pytest.raises(ValueError) as e:
            io.load_points(path)
    msg = str(e.value)
    assert msg.startswith(str(path)) and message in msg and "\n" not in msg


def test_csv_header_and_named_columns(tmp_path):
    (tmp_path / "a.csv").write_text("x,y,z\n0.01,0.02,0.03\n0.04,0.05,0.06\n")
    (tmp_path / "b.csv").write_text("id,z,x,y\n1,0.03,0.01,0.02\n")
    np.testing.assert_array_equal(io.load_points(tmp_path / "a.csv"), [[0.01, 0.02, 0.03], [0.04, 0.05, 0.06]])
    np.testing.assert_array_equal(io.load_points(tmp_path / "b.csv"), [[0.01, 0.02, 0.03]])
    with pytest.raises(ValueError, match="is a folder"):
        io.load_points(tmp_path)


def test_size_check_names_scale():
    with pytest.raises(ValueError, match=r"duck\.obj: the object is 1\.65 m across.*--scale 0\.1"):
        io.check_extent(np.array([[0.0, 0.0, 0.0], [1.65, 0.2, 0.1]]), "duck.obj")
    io.check_extent(np.array([[0.0, 0.0, 0.0], [0.19, 0.05, 0.04]]), "banana.obj")  # the largest built-in object


def test_outputs_are_world_readable(tmp_path):
    import matplotlib
    matplotlib.use("Agg")
    import os
    import stat

    import matplotlib.pyplot as plt

    from scoopjax import viz

    umask = os.umask(0o022)
    try:
        io.write_json(tmp_path / "a.json", {"x": 1})
        fig, _ = plt.subplots()
        viz.save(fig, str(tmp_path / "a.png"))
        plt.close(fig)
    finally:
        os.umask(umask)
    for f in ("a.json", "a.png"):
        assert stat.S_IMODE((tmp_path / f).stat().st_mode) == 0o644


def test_usage_errors_exit_2_and_version_and_objects(capsys):
    import scoopjax

    assert cli.main(["plan"]) == cli.EXIT_USAGE
    assert cli.main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"scoopjax {scoopjax.__version__}"
    assert cli.main(["objects"]) == 0
    out = capsys.readouterr().out
    assert "chips_can" in out and "lying_x" in out and "on_side" in out


def _plan_json(tmp_path):
    from scoopjax import sim

    path = tmp_path / "box_plan.json"
    io.write_json(path, sim.box_plan(sim.SimScene.from_object("box")))
    return path


def test_bad_inputs_exit_1_with_one_line(tmp_path, capsys):
    """The issue's list: missing file, folder without clouds, a 1.65 m mesh, corrupt PLY, non-JSON
    plan, unknown pose and object, a zero obstacle normal, a normal pointing down, the MP4 trap."""
    (tmp_path / "empty_dir").mkdir()
    big = tmp_path / "duck.stl"
    trimesh.creation.box(extents=(1.65, 0.4, 0.5)).export(big)
    (tmp_path / "bad.ply").write_bytes(b"not a ply")
    (tmp_path / "plan.txt").write_text("{not json")
    ball = _write(tmp_path / "ball.npy", "npy")
    plan = _plan_json(tmp_path)
    cases = [
        (["plan", str(tmp_path / "missing.ply"), "--plane-normal", "0", "0", "1"], "missing.ply: no such file"),
        (["plan", str(tmp_path / "empty_dir"), "--plane-normal", "0", "0", "1"], "holds no cloud or mesh file"),
        (["plan", str(tmp_path / "bad.ply"), "--plane-normal", "0", "0", "1"], "bad.ply: not a readable PLY"),
        (["plan", str(ball), "--plane-normal", "0", "0", "1", "--obstacle", "0", "0", "0", "0", "0", "0"], "normal"),
        (["plan", str(ball), "--plane-normal", "0", "0", "-1"], "points down"),
        (["plan", str(ball), "--plane-normal", "0", "0", "1", "--plane-point", "0", "0", "0.5"], "below the sliding plane"),
        (["simulate", str(tmp_path / "plan.txt"), "--object", "box"], "plan.txt: not a plan JSON"),
        (["simulate", str(plan), "--object", "box", "--pose", "sideways"], "--pose 'sideways'"),
        (["simulate", str(plan), "--object", "teapot"], "--object 'teapot'"),
        (["simulate", str(plan), "--object", "box", "--video", str(tmp_path / "v.avi")], "--video"),
        (["plan", str(ball), "--plane-normal", "0", "0", "1", "--thorough", "--population", "8"], "--thorough sets"),
    ]
    for argv, needle in cases:
        assert cli.main(argv) == cli.EXIT_BAD_INPUT, argv
        line = _one_error_line(capsys.readouterr().err, needle)
        assert line.startswith(f"scoopjax {argv[0]}: error: "), line
    # Issue 28: a 1.65 m mesh may be a real object larger than the hand: "no grasp" (exit 3) with the
    # reason and the --scale that would fit, not bad input; 200 m (a file in mm) is bad input.
    assert cli.main(["plan", str(big), "--plane-normal", "0", "0", "1"]) == cli.EXIT_NO_GRASP
    out = capsys.readouterr().out
    assert "duck.stl: NO GRASP FOUND (exceeds the scoop" in out and "--scale 0.1 would make it 0.165 m" in out
    trimesh.creation.box(extents=(165.0, 40.0, 50.0)).export(big)
    assert cli.main(["plan", str(big), "--plane-normal", "0", "0", "1"]) == cli.EXIT_BAD_INPUT
    assert "--scale 0.001 would make it 0.165 m" in _one_error_line(capsys.readouterr().err, "duck.stl")


def test_mp4_without_ffmpeg_is_an_error_not_a_gif(tmp_path, capsys):
    pytest.importorskip("imageio")
    try:
        import imageio_ffmpeg  # noqa: F401
        pytest.skip("imageio-ffmpeg is installed: MP4 works")
    except ImportError:
        pass
    assert cli.main(["simulate", str(_plan_json(tmp_path)), "--object", "box", "--video", str(tmp_path / "v.mp4")]) == 1
    assert "imageio-ffmpeg" in _one_error_line(capsys.readouterr().err, "v.mp4")
    assert not list(tmp_path.glob("v.*"))


def _zero_plan(feasible=False):
    import dataclasses

    import jax.numpy as jnp

    from scoopjax.model.results import Plan

    shapes = dict(x=(5,), contact_points=(10, 3), contact_normals=(10, 3), contact_mask=(10,), q=(2, 4),
                  T_world_hand=(4, 4), plane_normal=(3,), object_center=(3,), history=(3,))
    p = Plan(**{f.name: jnp.zeros(shapes.get(f.name, ())) for f in dataclasses.fields(Plan)})
    return dataclasses.replace(p, feasible=jnp.asarray(feasible), T_world_hand=jnp.eye(4).at[0, 3].set(-0.1),
                               plane_normal=jnp.array([0.0, 0.0, 1.0]), contact_mask=jnp.zeros(10, bool))


def test_no_grasp_exits_3_and_says_so(tmp_path, capsys, monkeypatch):
    """A plan without a grasp: printed as such, JSON marked, picture bannered, exit 3 (no compile:
    the planner is replaced by one that returns an infeasible plan)."""
    import scoopjax

    monkeypatch.setattr(scoopjax, "plan", lambda *a, **k: _zero_plan())
    ball = _write(tmp_path / "ball.npy", "npy")
    rc = cli.main(["plan", str(ball), "--plane-normal", "0", "0", "1", "--json", str(tmp_path / "p.json"),
                   "--png", str(tmp_path / "p.png")])
    assert rc == cli.EXIT_NO_GRASP
    assert "NO GRASP FOUND (infeasible)" in capsys.readouterr().out
    d = json.loads((tmp_path / "p.json").read_text())
    assert d["grasp_found"] is False and d["no_grasp_reason"] == "infeasible"
    assert (tmp_path / "p.png").stat().st_size > 10_000


def test_failed_simulation_exits_4(tmp_path, capsys, monkeypatch):
    from types import SimpleNamespace

    from scoopjax import sim

    monkeypatch.setattr(sim, "simulate", lambda *a, **k: SimpleNamespace(success=False, reason="rose -8.7 cm", lift=-0.087))
    assert cli.main(["simulate", str(_plan_json(tmp_path)), "--object", "box"]) == cli.EXIT_SIM_FAILED
    assert "FAILURE: rose -8.7 cm" in capsys.readouterr().out
    assert cli_format.worst([cli.EXIT_OK, cli.EXIT_NO_GRASP, cli.EXIT_SIM_FAILED]) == cli.EXIT_SIM_FAILED


def test_many_files_in_one_call_with_top_k_and_robot_output(tmp_path, capsys):
    """A folder of two clouds and one bad file: both planned (one compile), the bad one reported on
    its own line, exit 1; top-k candidates, the pre-grasp pose and the trajectory in the outputs."""
    src = tmp_path / "in"
    src.mkdir()
    _write(src / "ball.npy", "npy")
    np.savetxt(src / "box.xyz", box_cloud(200, (0.05, 0.05, 0.08)) + [0.1, 0.0, 0.0])
    (src / "bad.xyz").write_text("")
    out = tmp_path / "out"
    rc = cli.main(["plan", str(src), "--plane-normal", "0", "0", "1", *TINY, "--top-k", "3", "--json", str(out),
                   "--png", str(out), "--trajectory", str(out)])
    cap = capsys.readouterr()
    assert rc == cli.EXIT_BAD_INPUT
    _one_error_line(cap.err, "bad.xyz: the file is empty")
    assert "3 files in" in cap.out and "[1/3] bad.xyz" not in cap.out and "[2/3] ball.npy" in cap.out
    for stem in ("ball", "box"):
        d = json.loads((out / f"{stem}.json").read_text())
        assert d["generations"] >= 1 and d["initial_best_fitness"] is not None
        assert abs(d["improvement_over_initial"] - (d["fitness"] - d["initial_best_fitness"])) < 1e-6
        cands = d["candidates"]
        assert 1 <= len(cands) <= 3 and cands[0]["x"] == d["x"]
        assert all(a["fitness"] >= b["fitness"] - 1e-6 for a, b in itertools.pairwise(cands))
        pose = d["hand_pose"]
        T = np.asarray(d["T_world_hand"])
        np.testing.assert_allclose(_quat_to_matrix(pose["quaternion_wxyz"]), T[:3, :3], atol=ATOL_POSE)
        np.testing.assert_allclose(pose["position_m"], T[:3, 3], atol=ATOL_POSE)
        traj = json.loads((out / f"{stem}_trajectory.json").read_text())
        assert traj["schema"] == "scoopjax.trajectory" and traj["schema_version"] == 1
        assert (out / f"{stem}.png").stat().st_size > 10_000


def test_grasp_on_a_file_names_the_viewpoint_it_assumed(tmp_path, capsys):
    np.save(tmp_path / "noise.npy", np.random.default_rng(0).uniform(-0.5, 0.5, size=(2000, 3)) + [0, 0, 1.0])
    assert cli.main(["grasp", str(tmp_path / "noise.npy")]) == cli.EXIT_BAD_INPUT
    assert "--viewpoint 0 0 0" in _one_error_line(capsys.readouterr().err, "noise.npy")


def test_plan_a_mesh_and_simulate_it(tmp_path, capsys):
    """`plan MESH --simulate`: the mesh is planned (tiny settings), decomposed and executed; the
    exit code and the JSON agree with what was printed."""
    box = trimesh.creation.box((0.06, 0.06, 0.04)).apply_translation((0.0, 0.0, 0.02))
    box.export(tmp_path / "box.stl")
    rc = cli.main(["plan", str(tmp_path / "box.stl"), "--plane-normal", "0", "0", "1", *TINY, "--simulate",
                   "--mass", "0.1", "--json", str(tmp_path / "p.json")])
    out = capsys.readouterr().out
    d = json.loads((tmp_path / "p.json").read_text())
    assert "simulated execution (C MuJoCo)" in out and "1 convex parts, mass 100 g" in out
    sim_ok = d["simulation"]["success"]
    assert ("SUCCESS" in out) == sim_ok
    want = cli.EXIT_SIM_FAILED if not sim_ok else (cli.EXIT_OK if d["grasp_found"] else cli.EXIT_NO_GRASP)
    assert rc == want


def test_command_line_and_planner_import_without_evosax():
    """A warm `scoopjax plan` never traces the search, so it must not pay evosax's import (≈ 1 s)."""
    import subprocess
    import sys

    code = "import sys, scoopjax.cli, scoopjax.planning.planner, scoopjax.planning.search; print('evosax' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out[-1] == "False"


def test_cli_verify_simulates_the_candidates_and_records_them(tmp_path, capsys):
    """--verify K: the JSON holds K candidates with simulated counts; the exit code follows the verdict."""
    from conftest import sphere_cloud

    p = tmp_path / "ball.npy"
    np.save(p, sphere_cloud(300))  # test_planner's top-k cloud: the tiny search finds grasps on it
    tiny = ["--points", "64", "--population", "8", "--generations", "2"]  # test_planner's top-k settings: one compile
    rc = cli.main(["plan", str(p), "--plane-normal", "0", "0", "1", *tiny, "--verify", "3", "--verify-perturbations", "2",
                   "--json", str(tmp_path / "plan.json")])
    d = json.loads((tmp_path / "plan.json").read_text())
    v = d["verification"]
    assert 1 <= len(v["candidates"]) <= 3
    assert all(c["trials"] == (2 if c["grasp_found"] else 0) and 0 <= c["successes"] <= c["trials"]
               for c in v["candidates"])
    assert d["grasp_found"] and sum(c["trials"] for c in v["candidates"]) >= 2  # something was simulated
    assert rc == (cli.EXIT_OK if v["verified"] else cli.EXIT_SIM_FAILED)
    assert "verification: " in capsys.readouterr().out
    assert cli.main(["plan", str(p), "--plane-normal", "0", "0", "1", "--verify", "0"]) == cli.EXIT_BAD_INPUT
    assert "--verify 0" in capsys.readouterr().err


def test_thorough_flag_is_the_thorough_preset():
    """``--thorough`` plans with ``SearchConfig.thorough()`` (the algorithm still chosen by ``--algorithm``)."""
    from scoopjax.planning.search import SearchConfig

    p = argparse.ArgumentParser()
    options.add_planning_options(p)
    kw = options.planning_kwargs(p.parse_args(["--thorough", "--algorithm", "de"]))
    assert kw["search"] == SearchConfig.thorough("de")
    assert options.planning_kwargs(p.parse_args([]))["search"] == SearchConfig()


def test_demo_says_where_it_writes(tmp_path, capsys, monkeypatch):
    """Issue 28: the demo names its output folder (absolute) before it plans (no compile: the
    planner is replaced by one that returns an infeasible plan)."""
    import scoopjax

    monkeypatch.setattr(scoopjax, "plan", lambda *a, **k: _zero_plan())
    monkeypatch.chdir(tmp_path)
    rc = cli.main(["demo", "--points", "256"])
    out = capsys.readouterr().out.splitlines()
    where = tmp_path / "scoopjax_demo"
    assert rc == cli.EXIT_NO_GRASP
    assert f"demo: writes demo_plan.json and demo_plan.png into {where} (another folder: --out DIR)" in out
    assert out.index(next(ln for ln in out if ln.startswith("demo: writes"))) < out.index(
        next(ln for ln in out if ln.startswith("plan for ")))  # said before the plan, not after
    assert (where / "demo_plan.json").exists()


def test_plan_names_the_non_finite_values_of_a_cloud(tmp_path, capsys):
    """Issue 28: a cloud with +inf gets one line naming the file and the values (it was 'the object
    is inf m across ... --scale 0 would make it nan m')."""
    pts = PTS.copy()
    pts[7] = [np.inf, 0.0, 0.0]
    np.save(tmp_path / "inf.npy", pts)
    assert cli.main(["plan", str(tmp_path / "inf.npy"), "--plane-normal", "0", "0", "1"]) == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"scoopjax plan: error: {tmp_path / 'inf.npy'}: 1 of 300 points have non-finite coordinates "
                   "(1 +inf; the first is row 7: [inf, 0.0, 0.0]); remove those rows from the file"]


def test_plan_of_a_floating_object_is_no_grasp_exit_3_with_the_reason(tmp_path, capsys):
    """A 60 mm ball 170 mm above the given plane is no object on it: NO GRASP FOUND (exit 3), not bad input (1)."""
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(2000, 3))
    pts = 0.03 * pts / np.linalg.norm(pts, axis=1, keepdims=True) + [0.0, 0.0, 0.2]
    np.save(tmp_path / "ball.npy", pts)
    rc = cli.main(["plan", str(tmp_path / "ball.npy"), "--plane-normal", "0", "0", "1", "--plane-offset", "0"])
    out = capsys.readouterr().out
    assert rc == cli.EXIT_NO_GRASP == 3
    assert "NO GRASP FOUND" in out and "not touching the plane" in out
