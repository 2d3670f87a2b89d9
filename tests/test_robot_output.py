"""Robot-facing outputs: the trajectory export, a user's mesh in physics, the compilation cache."""

from __future__ import annotations

import copy
import itertools
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest
import trimesh

from scoopjax import cache, cli, spatial
from scoopjax.model.hand import HandParams
from scoopjax.sim import ControllerConfig, SimScene, box_plan
from scoopjax.sim import mesh as mesh_lib
from scoopjax.workflows import trajectory

ATOL_POSE = 1e-9  # float64 host arithmetic
RTOL_VOLUME = 0.15  # CoACD's parts cover the mesh's volume to within 15 % (hulls overlap a little)


def _quat_to_matrix(q):
    """The independent reference: SciPy's rotation of a (w, x, y, z) quaternion."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_quat(np.asarray(q, np.float64), scalar_first=True).as_matrix()


def test_trajectory_follows_the_execution_script():
    sc = SimScene.box()
    plan = box_plan(sc, alpha=0.2)
    verts = sc.world_vertices()
    traj = trajectory.from_plan(plan, verts)
    cfg, hand = ControllerConfig(), HandParams()
    wps = traj["waypoints"]
    t = [w["t_s"] for w in wps]
    assert traj["schema_version"] == trajectory.SCHEMA_VERSION == 1 and np.all(np.diff(t) >= 0)
    T = np.asarray(plan["T_world_hand"])
    n = np.asarray(plan["plane_normal"], float) / np.linalg.norm(plan["plane_normal"])
    p_pre = T[:3, 3] + hand.scoop_thickness * n
    # The slide starts start_gap short of the object's nearest point along the hand's +x.
    x_a = T[:3, 0]
    s = max(hand.scoop_length - ((verts - p_pre) @ x_a).min() + cfg.start_gap, cfg.min_slide)
    assert abs(traj["slide_length_m"] - s) < ATOL_POSE
    first = np.asarray(wps[0]["position_m"])
    np.testing.assert_allclose(first, p_pre - s * x_a + cfg.approach_height * n, atol=ATOL_POSE)
    slide = [w for w in wps if w["phase"] == "slide"]
    np.testing.assert_allclose(slide[-1]["position_m"], p_pre, atol=ATOL_POSE)
    assert slide[0]["tilt_rad"] == 0.0 and abs(slide[-1]["tilt_rad"] - 0.2) < 1e-9
    assert all(a["tilt_rad"] <= b["tilt_rad"] + 1e-12 for a, b in itertools.pairwise(slide))
    assert abs(slide[-1]["t_s"] - slide[0]["t_s"] - s / cfg.slide_speed) < 1e-6
    move = next(w for w in wps if w["phase"] == "move")
    np.testing.assert_allclose(move["position_m"], p_pre + [0, 0, cfg.lift_height], atol=ATOL_POSE)
    for w in wps:
        Tw = np.asarray(w["T_world_hand"])
        np.testing.assert_allclose(_quat_to_matrix(w["quaternion_wxyz"]), Tw[:3, :3], atol=1e-12)
    ev = [e["t_s"] for e in traj["events"]]
    assert ev == sorted(ev) and [e["event"] for e in traj["events"]][0] == "plane_contact"
    json.dumps(traj)  # JSON-ready


def test_quaternion_of_every_branch():
    rng = np.random.default_rng(0)
    for _ in range(200):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        q = q if q[0] >= 0 else -q
        np.testing.assert_allclose(spatial.quat_wxyz(_quat_to_matrix(q)), q, atol=1e-9)
    for R in (np.diag([1.0, -1, -1]), np.diag([-1.0, 1, -1]), np.diag([-1.0, -1, 1])):  # half turns: w = 0
        np.testing.assert_allclose(_quat_to_matrix(spatial.quat_wxyz(R)), R, atol=1e-12)


def test_mesh_scene_mass_frame_and_plan_transform():
    box = trimesh.creation.box((0.04, 0.06, 0.02))
    sc, T = mesh_lib.scene_from_mesh(box, density=800.0, plane_normal=[0, 0, 1], cache=False)
    assert len(sc.parts) == 1 and abs(sc.mass - 800.0 * 0.04 * 0.06 * 0.02) < 1e-12
    assert abs(sc.world_vertices()[:, 2].min()) < 1e-12 and abs(T[2, 3] - 0.01) < 1e-12
    with pytest.raises(ValueError, match="not both"):
        mesh_lib.scene_from_mesh(box, mass=0.1, density=800.0, cache=False)
    R = spatial.rotation_to_z([0.0, 0.6, 0.8])
    np.testing.assert_allclose(R @ [0.0, 0.6, 0.8], [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)


def test_concave_mesh_is_decomposed_and_cached(tmp_path, monkeypatch):
    coacd = pytest.importorskip("coacd")
    monkeypatch.setenv(cache.ENV, str(tmp_path / "jax"))
    # An L-shaped prism (80 x 60 mm arms 20 mm wide, 20 mm thick): concave, so more than one part.
    L2 = np.array([[0, 0], [8, 0], [8, 2], [2, 2], [2, 6], [0, 6]], float) * 0.01
    fan = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5]])
    ell = trimesh.creation.extrude_triangulation(L2, fan, 0.02)
    assert ell.is_watertight and abs(ell.volume - 0.02 * (0.08 * 0.02 + 0.02 * 0.04)) < 1e-9
    parts = mesh_lib.convex_parts(ell, max_parts=4)
    assert 2 <= len(parts) <= 4 and all(len(p) <= mesh_lib.MAX_PART_VERTICES for p in parts)
    vol = sum(trimesh.Trimesh(p).convex_hull.volume for p in parts)
    assert abs(vol - ell.volume) <= RTOL_VOLUME * ell.volume
    lo, hi = ell.bounds
    assert all((p >= lo - 2e-3).all() and (p <= hi + 2e-3).all() for p in parts)
    assert list((tmp_path / "jax" / "coacd").glob("*.npz"))  # cache.coacd_dir(): inside $SCOOPJAX_CACHE_DIR

    def boom(*a, **k):
        raise AssertionError("the cache was not used")

    monkeypatch.setattr(coacd, "run_coacd", boom)
    again = mesh_lib.convex_parts(ell, max_parts=4)
    assert len(again) == len(parts) and all(np.array_equal(a, b) for a, b in zip(again, parts, strict=True))


def test_simulate_a_user_mesh_like_the_built_in_box(tmp_path, capsys):
    """The built-in box's plan, run on the same box given as a mesh file (z up, and y up with the
    plan moved into that frame), has the built-in object's outcome."""
    sc = SimScene.box()
    plan = box_plan(sc)
    (tmp_path / "plan.json").write_text(json.dumps(plan))
    rc_builtin = cli.main(["simulate", str(tmp_path / "plan.json"), "--object", "box"])
    out_builtin = capsys.readouterr().out.strip().splitlines()[-1]
    box = trimesh.creation.box((0.06, 0.06, 0.04)).apply_translation((0.0, 0.0, 0.02))
    box.export(tmp_path / "box.stl")
    mass = str(sc.mass)
    assert cli.main(["simulate", str(tmp_path / "plan.json"), "--mesh", str(tmp_path / "box.stl"), "--mass", mass]) == rc_builtin
    assert capsys.readouterr().out.strip().splitlines()[-1] == out_builtin
    # The same in a y-up file frame (the usual OBJ/glTF convention), in millimetres.
    R = np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]])  # world z -> file y (third column)
    T = np.eye(4)
    T[:3, :3] = R
    box.copy().apply_transform(T).apply_scale(1e3).export(tmp_path / "box_yup.stl")
    plan_y = mesh_lib.transform_plan(plan, T)
    assert np.allclose(plan_y["plane_normal"], [0, 1, 0])
    (tmp_path / "plan_y.json").write_text(json.dumps(plan_y))
    rc = cli.main(["simulate", str(tmp_path / "plan_y.json"), "--mesh", str(tmp_path / "box_yup.stl"),
                   "--scale", "1e-3", "--mass", mass])
    assert rc == rc_builtin and capsys.readouterr().out.strip().splitlines()[-1] == out_builtin


def test_cache_location_and_switch(tmp_path, monkeypatch):
    import jax

    assert cache.cache_dir({cache.ENV: "off"}) is None and cache.cache_dir({cache.ENV: "OFF "}) is None
    assert cache.cache_dir({cache.ENV: str(tmp_path)}) == tmp_path
    assert cache.cache_dir({"XDG_CACHE_HOME": str(tmp_path)}) in (tmp_path / "scoopjax" / "jax", cache.default_dir())
    keys = ("jax_compilation_cache_dir", "jax_persistent_cache_min_compile_time_secs",
            "jax_persistent_cache_min_entry_size_bytes", "jax_compilation_cache_max_size")
    before = {k: getattr(jax.config, k) for k in keys}
    try:
        assert cache.enable({cache.ENV: str(tmp_path / "c")}) == tmp_path / "c"
        assert jax.config.jax_compilation_cache_dir == str(tmp_path / "c")
        assert jax.config.jax_persistent_cache_min_compile_time_secs == 0
        assert jax.config.jax_compilation_cache_max_size == cache.MAX_BYTES  # bounded: JAX locks it
    finally:
        for k, v in before.items():
            jax.config.update(k, v)


def test_stored_program_round_trip_and_damaged_file(tmp_path, monkeypatch):
    """aot_call stores a compiled program (one with a sort, whose kernel XLA:CPU builds lazily), a
    later call with an empty in-process table loads it bit for bit without compiling, and a damaged
    file is replaced instead of failing the call. Files are readable (mode 0644)."""
    import jax
    import jax.numpy as jnp

    def fn(a):
        return {"s": jnp.sort(a) * 2.0, "i": jnp.argsort(a)}

    x = jnp.asarray(np.random.default_rng(3).normal(size=37), jnp.float32)
    treedef = jax.tree_util.tree_structure(fn(x))
    ref = jax.jit(fn)(x)
    monkeypatch.setattr(cache, "_AOT_DIR", tmp_path / "aot")
    monkeypatch.setattr(cache, "_LOADED", {})
    first = cache.aot_call("t", fn, (x,), "", treedef)
    (stored,) = (tmp_path / "aot").glob("t-*.jaxexec")
    assert stored.stat().st_mode & 0o777 == 0o644
    cache._LOADED.clear()
    compiles = []
    monkeypatch.setattr(jax.stages.Lowered, "compile", lambda *a, **k: compiles.append(1))
    second = cache.aot_call("t", fn, (x,), "", treedef)
    assert not compiles and len(cache._LOADED) == 1
    monkeypatch.undo()
    monkeypatch.setattr(cache, "_AOT_DIR", tmp_path / "aot")
    monkeypatch.setattr(cache, "_LOADED", {})
    stored.write_bytes(b"not an executable")
    third = cache.aot_call("t", fn, (x,), "", treedef)
    assert stored.stat().st_size > 1000  # stored again
    for out in (first, second, third):
        for k in ("s", "i"):
            np.testing.assert_array_equal(np.asarray(out[k]), np.asarray(ref[k]))


@pytest.mark.slow
def test_second_process_loads_the_cached_programs(tmp_path):
    """Two `scoopjax plan` processes with one cache folder: the first fills it, both print the same plan."""
    np.save(tmp_path / "ball.npy", np.random.default_rng(0).normal(size=(300, 3)) * 0.02
            + [0, 0, 0.04])
    env = dict(os.environ, SCOOPJAX_CACHE_DIR=str(tmp_path / "cache"))
    argv = [sys.executable, "-c", "import sys; from scoopjax.cli import main; sys.exit(main())", "plan",
            str(tmp_path / "ball.npy"), "--plane-normal", "0", "0", "1", "--points", "64", "--population", "8"]
    outs = []
    for _ in range(2):
        r = subprocess.run(argv, env=env, capture_output=True, text=True, timeout=900)
        assert r.returncode in (cli.EXIT_OK, cli.EXIT_NO_GRASP), r.stderr
        outs.append(r.stdout)
        assert any((tmp_path / "cache").iterdir())
    assert outs[0] == outs[1] and math.isfinite(len(outs[0]))


@pytest.mark.slow
def test_stored_plan_program_is_bit_identical_and_loaded_without_compiling(tmp_path, monkeypatch):
    """With the cache on, plan() goes through a stored compiled program: the same plan bit for bit,
    and a later process (here: the in-process table cleared) loads it from disk without compiling."""
    import jax

    import scoopjax
    from scoopjax.planning.search import SearchConfig

    cfg = scoopjax.ModelConfig(n_points=64)
    srch = SearchConfig(population_size=8, max_generations=2, min_generations=2, stall_window=2)
    pts = np.random.default_rng(0).normal(size=(300, 3)) * 0.02 + [0, 0, 0.04]
    ref = scoopjax.plan(pts, [0, 0, 1], key=jax.random.key(5), config=cfg, search=srch)
    keys = ("jax_compilation_cache_dir", "jax_persistent_cache_min_compile_time_secs",
            "jax_persistent_cache_min_entry_size_bytes", "jax_compilation_cache_max_size")
    before = {k: getattr(jax.config, k) for k in keys}
    try:
        cache.enable({cache.ENV: str(tmp_path)})
        a = scoopjax.plan(pts, [0, 0, 1], key=jax.random.key(5), config=cfg, search=srch)
        assert list((tmp_path / "aot").glob("plan-*.jaxexec"))
        cache._LOADED.clear()

        def no_export(*a, **k):
            raise AssertionError("compiled again")

        monkeypatch.setattr(jax.stages.Lowered, "compile", no_export)
        b = scoopjax.plan(pts, [0, 0, 1], key=jax.random.key(5), config=cfg, search=srch)
        assert len(cache._LOADED) == 1  # the aot path ran (a fallback would not fill the table)
    finally:
        cache._AOT_DIR = None
        cache._LOADED.clear()
        for k, v in before.items():
            jax.config.update(k, v)
    for p in (a, b):
        for x, y in zip(jax.tree_util.tree_leaves(p), jax.tree_util.tree_leaves(ref), strict=True):
            np.testing.assert_array_equal(np.asarray(x), np.asarray(y))


POSE_TOL_M = 1e-4
"""Issue 28: the trajectory's robot poses agree with the simulated hand's H to 0.1 mm."""
ROT_TOL_RAD = math.radians(0.1)


@pytest.mark.parametrize("alpha, d, scene", [(0.0, 0.02, "table"), (0.2, 0.04, "table"), (0.1, 0.02, "wall"),
                                              (0.0, 0.03, "tall")])
def test_replaying_the_trajectorys_poses_on_the_mujoco_hand_reaches_each(alpha, d, scene):
    """Replay the JSON's ``poses`` (approach, pregrasp, slide_end, lift) as wrist set-points on the
    MuJoCo hand (gravity on, contacts off: a kinematic replay; the object moved away) and read back
    the palm frame H: each pose is reached to 0.1 mm and 0.1°, the scoop plate's underside on the
    plane at the pregrasp and the slide's end (the plan JSON's old ``pregrasp_pose`` was the
    slide's end, 1.5 mm low); on a table, down a wall, and for a tall object (fingertips lead)."""
    import mujoco

    from scoopjax.sim.controller import as_plan
    from scoopjax.sim.rollout import WRIST_JOINTS, _qadr, build_model
    from scoopjax.sim.schedule import schedule

    if scene == "wall":  # a slide down a wall (normal -y), the gelatin box standing at it
        import jax

        from scoopjax.workflows.scenario import setup_wall

        sc = setup_wall(jax.random.key(0), "gelatin_box", "default", 0.0, "wall").sim_scene
        down = sc.R_world_plane.T @ [0.0, 0.0, -1.0]  # γ that heads the scoop down the wall
        gamma = math.atan2(down[1], down[0])
    elif scene == "tall":  # tall enough that the fingertips, not the scoop tip, lead the slide
        sc = SimScene.from_object("cracker_box")
    else:
        sc = SimScene.box()
    plan = box_plan(sc, alpha=alpha, d=d, gamma=gamma if scene == "wall" else 0.0)
    traj = json.loads(json.dumps(trajectory.from_plan(plan, sc.world_vertices())))  # through JSON, as a driver reads it
    poses = traj["poses"]
    assert list(poses) == ["approach", "pregrasp", "slide_end", "lift"]
    assert [poses[k]["t_s"] for k in poses] == sorted(poses[k]["t_s"] for k in poses)
    # the slide starts where the simulated controller starts it (one home of that geometry)
    hand, cfg = HandParams(), ControllerConfig()
    sch = schedule(as_plan(plan), sc, hand=hand, physics=None, cfg=cfg)
    R_wp, o = sc.R_world_plane, np.asarray(sc.plane_origin, float)
    np.testing.assert_allclose((R_wp.T @ (np.asarray(poses["approach"]["position_m"]) - o)), sch.wrist0[:3],
                               atol=1e-9)
    m = copy.deepcopy(build_model(sc))  # a copy: build_model's cached model is shared by every later rollout
    m.geom_contype[:] = 0  # kinematics: where H goes when commanded (contacts are the rollout's business)
    m.geom_conaffinity[:] = 0
    data = mujoco.MjData(m)
    a_obj = _qadr(m, "object")
    data.qpos[a_obj:a_obj + 3] = [5.0, 5.0, 5.0]  # out of the hand's way (it falls freely, touching nothing)
    act = {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, i): i for i in range(m.nu)}
    palm = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "palm")
    for name, v in zip(WRIST_JOINTS, sch.wrist0, strict=True):
        data.qpos[_qadr(m, name)] = v
    data.qpos[_qadr(m, "dove_r")], data.qpos[_qadr(m, "dove_l")] = sch.theta
    data.ctrl[act["dove_r"]], data.ctrl[act["dove_l"]] = sch.theta
    for name, pose in poses.items():
        T = np.asarray(pose["T_world_hand"])
        p_P = R_wp.T @ (T[:3, 3] - o)
        x_P = R_wp.T @ T[:3, 0]
        target = [p_P[0], p_P[1], p_P[2], math.atan2(x_P[1], x_P[0]), 0.0, 0.0]
        for _ in range(int(1.5 / m.opt.timestep)):
            for jn, v in zip(WRIST_JOINTS, target, strict=True):
                # the arm's gravity feed-forward, as a robot's controller has: the simulated wrist
                # servo is compliant (its kp sags ~1.8 mm under the fingers' weight in free air)
                dof = m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, jn)]
                data.ctrl[act[jn]] = v + (data.qfrc_bias[dof] - data.qfrc_gravcomp[dof]) / m.actuator_gainprm[act[jn], 0]
            mujoco.mj_step(m, data)
        got_p = data.xpos[palm]
        got_R = data.xmat[palm].reshape(3, 3)
        assert np.linalg.norm(got_p - T[:3, 3]) <= POSE_TOL_M, (name, (got_p - T[:3, 3]) * 1e3)
        angle = math.acos(min(1.0, (np.trace(got_R.T @ T[:3, :3]) - 1) / 2))
        assert angle <= ROT_TOL_RAD, (name, math.degrees(angle))
        if name in ("pregrasp", "slide_end"):  # the plate's underside on the plane
            n = sc.unit_normal
            assert abs((T[:3, 3] - o) @ n - hand.scoop_thickness) <= 1e-9
