"""Command line and file formats: a round trip through every reader, clear errors, the demo."""

from __future__ import annotations

import json
from importlib import resources

import numpy as np
import pytest
import trimesh

from conftest import box_cloud
from scoopjax import cli, io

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


@pytest.mark.parametrize("content, message", [("", "expected"), ("1 2\n3 4\n", "expected|could not read")])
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
    assert rc == 0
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

    from scoopjax import scene

    cloud = scene.sample_cloud(jax.random.key(0), "gelatin_box", 512)
    np.save(tmp_path / "g.npy", cloud)
    assert cli.main(["plan", str(tmp_path / "g.npy"), "--plane-normal", "0", "0", "1", "--json", str(tmp_path / "p.json")]) == 0
    rc = cli.main(["simulate", str(tmp_path / "p.json"), "--object", "gelatin_box"])
    out = capsys.readouterr().out
    assert rc in (0, 2) and ("SUCCESS" in out or "FAILURE" in out)
    assert (rc == 0) == ("SUCCESS" in out)
    assert cli.main(["simulate", str(tmp_path / "missing.json"), "--object", "gelatin_box"]) == 1


def test_cli_grasp_plans_on_each_touched_plane(tmp_path, capsys):
    """A gelatin box against a wall: both the table and the wall are candidates; the best is written."""
    out = tmp_path / "g.json"
    rc = cli.main(["grasp", "wall:gelatin_box", "--json", str(out), "--png", str(tmp_path / "g.png")])
    assert rc == 0
    text = capsys.readouterr().out
    assert "(table," in text and "(wall," in text
    d = json.loads(out.read_text())
    assert d["sliding_plane"] in ("table", "wall") and (tmp_path / "g.png").stat().st_size > 0
    assert abs(np.linalg.norm(d["sliding_plane_normal"]) - 1.0) < 1e-6
    assert cli.main(["grasp", "wall:gelatin_box", "--plane", "box_floor"]) == 1
    assert "no candidate plane of kind 'box_floor'" in capsys.readouterr().err
