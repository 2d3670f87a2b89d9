"""``scoopjax simulate``'s input checks, plan<->object consistency, the wall scene for meshes, the
collision options, and help text on every option (issue 28).

References: the built-in object's own simulation (the same box as a mesh file must give the same
scene and outcome), ``plan``'s messages and exit codes (cli.py's table), the file sizes and face
counts written here.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import trimesh

from scoopjax import cli, io
from scoopjax.cli import options
from scoopjax.cli import simulate as cli_simulate
from scoopjax.sim import SimScene, box_plan, simulate
from scoopjax.sim import mesh as mesh_lib

TOL_POSE_M = 1e-7
"""Pose agreement of two constructions of one scene (m): STL stores float32 coordinates, and
0.4 m × 2⁻²⁴ ≈ 2.4e-8 m is their rounding step in the shifted file frames used here."""
BOX_SIZE_M = (0.06, 0.06, 0.04)
"""SimScene.box()'s default box (m)."""


def _plan_file(tmp_path, d, name="plan.json"):
    path = tmp_path / name
    path.write_text(json.dumps(d))
    return path


def _box_stl(tmp_path, name="box.stl", scale=1.0, T=None):
    """The built-in box as a mesh file, bottom on z = 0 of the file frame (times ``scale``), moved by ``T``."""
    m = trimesh.creation.box(BOX_SIZE_M).apply_translation((0.0, 0.0, BOX_SIZE_M[2] / 2))
    if T is not None:
        m.apply_transform(T)
    m.apply_scale(scale)
    m.export(tmp_path / name)
    return tmp_path / name


def _err_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert err and "Traceback" not in "\n".join(err)
    return err[-1]


# --------------------------------------------------------------------------------------------
# 1. Input checks: the plan JSON and the mesh, plan's messages and exit codes
# --------------------------------------------------------------------------------------------


def test_plan_json_is_size_checked_before_it_is_read(tmp_path, monkeypatch, capsys):
    d = dict(box_plan(SimScene.box()), notes="x" * 4096)
    path = _plan_file(tmp_path, d)
    monkeypatch.setenv(io.ENV_MAX_MB, str(2048 / 2**20))  # a 2 KiB limit; the file is > 4 KiB
    assert cli.main(["simulate", str(path), "--object", "box"]) == cli.EXIT_BAD_INPUT
    line = _err_line(capsys)
    assert "plan.json: the plan file is" in line and io.ENV_MAX_MB in line


@pytest.mark.parametrize("broken, says", [
    ({"x": [0, 0, 0.02, 0, 0]}, "plan lacks a field"),
    ({"T_world_hand": [[1, 0, 0], [0, 1, 0]]}, "T_world_hand must have shape (4, 4)"),
    ({"T_world_hand": (np.eye(4) * np.nan).tolist()}, "non-finite"),
])
def test_an_invalid_plan_is_bad_input_with_a_mesh_too(tmp_path, capsys, broken, says):
    """On 41cb5ab the mesh path moved the plan before validating it: KeyError/IndexError tracebacks."""
    d = box_plan(SimScene.box())
    if "x" in broken and len(broken) == 1:
        d = {"x": broken["x"], "plane_normal": d["plane_normal"]}
    else:
        d = dict(d, **broken)
    path = _plan_file(tmp_path, d)
    rc = cli.main(["simulate", str(path), "--mesh", str(_box_stl(tmp_path)), "--mass", "0.1"])
    assert rc == cli.EXIT_BAD_INPUT
    line = _err_line(capsys)
    assert line.startswith("scoopjax simulate: error: ") and says in line and "plan.json" in line


def test_a_mesh_in_mm_read_as_metres_is_refused_with_the_scale_hint(tmp_path, capsys):
    """The issue's milk carton: a file in mm read as metres (60 m here) was simulated and reported as
    a physics failure (exit 4); now exit 1 naming --scale."""
    path = _plan_file(tmp_path, box_plan(SimScene.box()))
    mm = _box_stl(tmp_path, "box_mm.stl", scale=1e3)
    rc = cli.main(["simulate", str(path), "--mesh", str(mm), "--mass", "0.1"])
    assert rc == cli.EXIT_BAD_INPUT
    line = _err_line(capsys)
    assert "box_mm.stl: the object is 60 m across" in line and "--scale" in line and "1e-3" in line
    assert "--scale 0.001 would make it 0.06 m" in line
    # ... and with the scale it is the built-in box again
    assert cli.main(["simulate", str(path), "--mesh", str(mm), "--scale", "1e-3", "--mass", "0.1"]) in (0, 4)


def test_mesh_size_and_face_limits(tmp_path, monkeypatch, capsys):
    path = _plan_file(tmp_path, box_plan(SimScene.box()))
    stl = _box_stl(tmp_path)  # 12 faces, 684 bytes
    monkeypatch.setenv(io.ENV_MAX_FACES, "10")
    assert cli.main(["simulate", str(path), "--mesh", str(stl), "--mass", "0.1"]) == cli.EXIT_BAD_INPUT
    assert "the mesh has 12 faces, more than the limit of 10" in _err_line(capsys)
    monkeypatch.delenv(io.ENV_MAX_FACES)
    monkeypatch.setenv(io.ENV_MAX_MB, str(500 / 2**20))
    assert cli.main(["simulate", str(path), "--mesh", str(stl), "--mass", "0.1"]) == cli.EXIT_BAD_INPUT
    assert "box.stl: the mesh file is" in _err_line(capsys)


def test_load_mesh_refuses_non_finite_vertices_and_counts_faces_after_loading(tmp_path, monkeypatch):
    obj = tmp_path / "bad.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 0 nan 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\n")
    with pytest.raises(ValueError, match=r"bad.obj: 1 of 4 vertices are not finite"):
        mesh_lib.load_mesh(obj, scale=0.01)
    glb = tmp_path / "box.glb"  # GLB: the header does not say; counted after loading
    trimesh.creation.box(BOX_SIZE_M).export(glb)
    assert io.header_face_count(glb) is None
    monkeypatch.setenv(io.ENV_MAX_FACES, "11")
    with pytest.raises(ValueError, match="the mesh has 12 faces, more than the limit of 11"):
        mesh_lib.load_mesh(glb)


# --------------------------------------------------------------------------------------------
# 2. Plan <-> object consistency
# --------------------------------------------------------------------------------------------


def test_a_plan_made_for_another_mesh_is_refused_unless_forced(tmp_path, capsys):
    """The issue's lemon plan on the bread mesh reported SUCCESS; now exit 1, and --force runs it."""
    lemon = _box_stl(tmp_path, "lemon.stl")
    bread = tmp_path / "bread.stl"
    trimesh.creation.box((0.05, 0.05, 0.04)).apply_translation((0, 0, 0.02)).export(bread)
    d = dict(box_plan(SimScene.box()), source_file=str(lemon), scale=1.0)
    path = _plan_file(tmp_path, d)
    assert cli.main(["simulate", str(path), "--mesh", str(bread), "--mass", "0.1"]) == cli.EXIT_BAD_INPUT
    line = _err_line(capsys)
    assert f"the plan was made for {lemon}, not bread.stl" in line and "--force" in line
    rc = cli.main(["simulate", str(path), "--mesh", str(bread), "--mass", "0.1", "--force"])
    assert rc in (cli.EXIT_OK, cli.EXIT_SIM_FAILED)
    captured = capsys.readouterr()
    assert "warning: the plan was made for" in captured.err and "(--force)" in captured.err
    assert captured.out.strip().splitlines()[-1].startswith(("SUCCESS", "FAILURE"))
    # The plan's own mesh, or a copy of it with the same bytes elsewhere: no warning.
    copy = tmp_path / "elsewhere"
    copy.mkdir()
    (copy / "lemon_copy.stl").write_bytes(lemon.read_bytes())
    for m in (lemon, copy / "lemon_copy.stl"):
        assert cli.main(["simulate", str(path), "--mesh", str(m), "--mass", "0.1"]) in (0, 4)
        assert "warning" not in capsys.readouterr().err


def test_a_plan_for_a_file_is_refused_on_a_built_in_object_and_the_scale_must_agree(tmp_path, capsys):
    lemon = _box_stl(tmp_path, "lemon.stl")
    path = _plan_file(tmp_path, dict(box_plan(SimScene.box()), source_file=str(lemon), scale=1.0))
    assert cli.main(["simulate", str(path), "--object", "box"]) == cli.EXIT_BAD_INPUT
    assert "not the built-in object 'box'" in _err_line(capsys)
    assert cli.main(["simulate", str(path), "--mesh", str(lemon), "--scale", "0.5", "--mass", "0.1"]) == 1
    assert "the plan was made with --scale 1, not --scale 0.5" in _err_line(capsys)
    obj_plan = _plan_file(tmp_path, dict(box_plan(SimScene.box()), source_object="apple"), "apple.json")
    assert cli.main(["simulate", str(obj_plan), "--object", "box"]) == cli.EXIT_BAD_INPUT
    assert "made for the built-in object 'apple', not 'box'" in _err_line(capsys)


def test_the_recorded_scale_is_the_default(tmp_path, capsys):
    """A plan made with --scale 1e-3 on a file in mm: simulate without --scale reads it in mm too."""
    mm = _box_stl(tmp_path, "box_mm.stl", scale=1e3)
    path = _plan_file(tmp_path, dict(box_plan(SimScene.box()), source_file=str(mm), scale=1e-3))
    rc_mm = cli.main(["simulate", str(path), "--mesh", str(mm), "--mass", "0.1"])
    out_mm = capsys.readouterr().out.strip().splitlines()[-1]
    rc = cli.main(["simulate", str(_plan_file(tmp_path, box_plan(SimScene.box()), "b.json")), "--object", "box"])
    assert (rc_mm, out_mm) == (rc, capsys.readouterr().out.strip().splitlines()[-1])


def test_plan_source_mismatch_cases():
    f = cli_simulate.plan_source_mismatch
    assert f({}, mesh="any.stl") is None and f({}, object_name="box") is None  # nothing recorded: not checked
    assert f({"source_file": "/gone/lemon.stl"}, mesh="/here/lemon.stl") is None  # moved: the name agrees
    assert f({"source_file": "/gone/lemon.stl"}, mesh="/here/bread.stl") == "the plan was made for /gone/lemon.stl, not bread.stl"
    assert f({"source_object": "apple"}, mesh="apple.stl").startswith("the plan was made for the built-in object")


# --------------------------------------------------------------------------------------------
# 3. --scene wall for a mesh: the built-in objects' wall, along the plan's slide
# --------------------------------------------------------------------------------------------


def _rigid(yaw, t):
    T = np.eye(4)
    c, s = math.cos(yaw), math.sin(yaw)
    T[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    T[:3, 3] = t
    return T


@pytest.mark.parametrize("yaw, t", [(0.0, (0.0, 0.0, 0.0)), (math.radians(90.0), (0.3, -0.2, 0.0)),
                                    (math.radians(-140.0), (-0.05, 0.4, 0.0))])
def test_mesh_wall_scene_is_the_built_in_wall_scene(tmp_path, yaw, t):
    """The built-in box on a wall scene, written as a mesh in a turned and shifted file frame with the
    plan moved into that frame: the same object, wall and hand pose in the simulator's world."""
    ref = SimScene.box(wall=0.0)
    plan = box_plan(ref)
    F = _rigid(yaw, t)  # world -> file
    stl = _box_stl(tmp_path, T=F)
    plan_file = mesh_lib.transform_plan(plan, F)
    m = mesh_lib.load_mesh(stl)
    sc, T = mesh_lib.scene_from_mesh(m, mass=ref.mass, plane_normal=plan_file["plane_normal"], cache=False)
    sc_w, T_w = cli_simulate.mesh_wall_scene(sc, T, mesh_lib.transform_plan(plan_file, T))
    moved = mesh_lib.transform_plan(plan_file, T_w)
    np.testing.assert_allclose(moved["T_world_hand"], plan["T_world_hand"], atol=TOL_POSE_M)
    assert len(sc_w.boxes) == len(ref.boxes) == 1
    for a, b in zip(sc_w.boxes[0], ref.boxes[0], strict=True):
        np.testing.assert_allclose(a, b, atol=TOL_POSE_M)
    got = np.unique(np.round(sc_w.world_vertices(), 6), axis=0)
    want = np.unique(np.round(ref.world_vertices(), 6), axis=0)
    np.testing.assert_allclose(got, want, atol=TOL_POSE_M)


def test_simulate_scene_wall_with_a_mesh_matches_the_built_in_object(tmp_path, capsys):
    """On 41cb5ab: exit 1, '--scene wall is only available with --object'."""
    ref = SimScene.box(wall=0.0)
    F = _rigid(math.radians(90.0), (0.3, -0.2, 0.0))
    stl = _box_stl(tmp_path, T=F)
    path_file = _plan_file(tmp_path, mesh_lib.transform_plan(box_plan(ref), F), "file.json")
    r = simulate(box_plan(ref), ref)  # the reference: SimScene.box's own wall scene, in the API
    rc = cli.main(["simulate", str(path_file), "--mesh", str(stl), "--mass", str(ref.mass), "--scene", "wall"])
    assert rc == (cli.EXIT_OK if r.success else cli.EXIT_SIM_FAILED)
    assert capsys.readouterr().out.strip().splitlines()[-1] == ("SUCCESS" if r.success else "FAILURE") + (
        f": {r.reason}" if r.reason else "")


# --------------------------------------------------------------------------------------------
# 4. Collision options and help texts
# --------------------------------------------------------------------------------------------


def test_collision_hull_skips_coacd_and_the_cli_constants_agree(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("PYTHONPATH", str(tmp_path / "nowhere"))
    assert options.COLLISIONS == mesh_lib.COLLISIONS and options.COACD_BUDGET_S == mesh_lib.COACD_BUDGET_S
    a = cli.build_parser().parse_args(["simulate", "p.json", "--mesh", "m.obj"])
    assert (a.collision, a.coacd_budget, a.force) == ("coacd", mesh_lib.COACD_BUDGET_S, False)
    a = cli.build_parser().parse_args(["plan", "m.obj", "--plane-normal", "0", "0", "1", "--simulate",
                                       "--collision", "hull", "--coacd-budget", "5"])
    assert (a.collision, a.coacd_budget) == ("hull", 5.0)
    path = _plan_file(tmp_path, box_plan(SimScene.box()))
    stl = _box_stl(tmp_path)
    assert cli.main(["simulate", str(path), "--mesh", str(stl), "--mass", "0.1", "--coacd-budget", "0"]) == 1
    assert "--coacd-budget 0: give a positive number of seconds" in _err_line(capsys)


def test_every_option_has_help_text():
    """Every option of every sub-command (and of the dataset command's own parser) says what it does."""
    import argparse

    from scoopjax.cli import dataset

    ap = cli.build_parser()
    sub = next(a for a in ap._actions if isinstance(a, argparse._SubParsersAction))
    missing = {}
    for name, p in [*sub.choices.items(), ("dataset (its own parser)", dataset.build_parser())]:
        lacking = [a.option_strings[0] if a.option_strings else a.dest for a in p._actions
                   if not isinstance(a, argparse._HelpAction) and not (a.help and a.help.strip())]
        if lacking:
            missing[name] = lacking
    assert missing == {}


def test_a_plan_whose_contacts_lie_on_this_object_runs_with_a_note(tmp_path, capsys):
    """A plan made on a cloud file of the built-in box (it names the file, not the object) runs on
    --object box when its contacts lie on the box's surface; 2 cm off, it is refused."""
    from scoopjax.sim import SimScene as S

    w = S.from_object("box").world_vertices()
    lo, hi = w.min(0), w.max(0)
    c = 0.5 * (lo + hi)
    on = [[hi[0], c[1], c[2]], [c[0], lo[1], c[2]], [c[0], c[1], lo[2]]]  # face centres of the box (reference)
    d = dict(box_plan(SimScene.box()), source_file=str(tmp_path / "cloud_of_the_box.npy"), scale=1.0, contact_points_m=on)
    path = _plan_file(tmp_path, d)
    assert cli.main(["simulate", str(path), "--object", "box"]) in (cli.EXIT_OK, cli.EXIT_SIM_FAILED)
    err = capsys.readouterr().err
    assert "note: the plan was made for" in err and "lie within" in err and "'box''s surface" in err
    off = [[hi[0] + 0.02, c[1], c[2]], *on[1:]]
    path = _plan_file(tmp_path, dict(d, contact_points_m=off), "off.json")
    assert cli.main(["simulate", str(path), "--object", "box"]) == cli.EXIT_BAD_INPUT
    assert "(its contact points lie up to 20 mm from 'box''s surface)" in _err_line(capsys)


def test_contact_gap_against_an_analytic_distance():
    """Points 0, 3 and 12 mm outside a box's face: the sampled gap is within the sample spacing."""
    box = trimesh.creation.box(BOX_SIZE_M)
    for dz, want in ((0.0, 0.0), (0.003, 0.003), (0.012, 0.012)):
        got = cli_simulate.contact_gap_m({"contact_points_m": [[0.0, 0.0, BOX_SIZE_M[2] / 2 + dz]]}, box)
        assert abs(got - want) <= 1.5e-3  # ~1 sample per mm²: nearest sample within ~1 mm
