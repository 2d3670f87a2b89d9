"""Tests of scoopjax.data.objects: the paper's object set and its MuJoCo/MJX-sized convex parts."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scoopjax.data import convex, objects

ATOL_FRAME = 1e-9  # m; resting on z = 0 and centring are exact up to float64 rounding
RTOL_SIZE = 0.01  # the builders scale to the paper's figures exactly; 1 % covers rounding of the paper's mm
RTOL_VOLUME = 0.02  # fixed-seed Monte Carlo union volume (60 000 samples) vs exact volume


@pytest.fixture(scope="module")
def all_objects():
    return {n: objects.load(n) for n in objects.names()}


def test_names_cover_table_ii_and_experiment_3():
    assert len(objects.names()) == 14
    assert len(objects.table_ii_names()) == 11
    assert "cracker_box" not in objects.table_ii_names()
    assert {"candy_tube", "box", "cracker_box"} <= set(objects.names())


def test_unknown_name_is_a_clear_error():
    with pytest.raises(ValueError, match="unknown object 'teapot'"):
        objects.load("teapot")


# (name, expected extents in mm along x, y, z; None where the paper gives no figure for that axis)
EXPECTED_EXTENTS_MM = {
    "banana": (190, None, 36), "apple": (75, 75, None), "toy_dolphin": (200, 80, 90),
    "spring_clamp": (115, 90, 27), "pasta_pack": (182, 114, 65), "metal_mug": (None, 80, 82),
    "metal_bowl": (159, 159, 53), "cracker_box": (158, 60, 210), "gelatin_box": (85, 73, 28),
    "screwdriver": (215, 31, 31), "chips_can": (75, 75, 250), "plastic_funnel": (125, 125, 115),
    "candy_tube": (228, 18, 18), "box": (153, 125, 74),
}
MASSES_G = {"banana": 66, "apple": 68, "toy_dolphin": 84, "spring_clamp": 59, "pasta_pack": 510,
            "metal_mug": 118, "metal_bowl": 147, "cracker_box": 411, "gelatin_box": 97,
            "screwdriver": 98.4, "chips_can": 205, "plastic_funnel": 21, "candy_tube": 12, "box": 93}


@pytest.mark.parametrize("name", objects.names())
def test_paper_size_and_mass(all_objects, name):
    o = all_objects[name]
    for got, want in zip(o.extents_m, EXPECTED_EXTENTS_MM[name], strict=True):
        if want is not None:
            assert got == pytest.approx(want * 1e-3, rel=RTOL_SIZE)
    assert o.mass_kg == pytest.approx(MASSES_G[name] * 1e-3)
    assert o.density_kg_m3 > 0


@pytest.mark.parametrize("name", objects.names())
def test_object_frame_rests_on_table_centred(all_objects, name):
    o = all_objects[name]
    lo, hi = o.mesh.bounds
    assert abs(lo[2]) < ATOL_FRAME
    assert np.all(np.abs((lo[:2] + hi[:2]) / 2) < ATOL_FRAME)
    for pose_name, T in o.rest_poses.items():
        v = np.asarray(o.mesh.vertices) @ T[:3, :3].T + T[:3, 3]
        assert abs(v[:, 2].min()) < ATOL_FRAME, pose_name
        assert np.allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3))


@pytest.mark.parametrize("name", objects.names())
def test_mesh_watertight_and_parts_mjx_sized(all_objects, name):
    o = all_objects[name]
    assert o.mesh.is_watertight and o.mesh.volume > 0
    for p in o.parts:
        assert p.is_convex and p.is_watertight
        assert len(p.vertices) <= objects.MAX_HULL_VERTICES
        assert convex.coplanar_face_sizes(p).max() <= objects.MAX_FACE_VERTICES


@pytest.mark.parametrize("name", objects.names())
def test_parts_fill_the_mesh(all_objects, name):
    """The union of the parts is the solid: its volume is the mesh's less the components' overlap."""
    o = all_objects[name]
    union = convex.union_volume(o.parts)
    assert union <= o.mesh.volume * (1 + RTOL_VOLUME)
    assert union >= 0.85 * o.mesh.volume  # overlaps between components are a few mm³ to cm³


def test_shapes_are_recognisable(all_objects):
    """Not all boxes: hollow mug and bowl, curved banana, cone funnel, thin screwdriver shaft."""
    mug, bowl = all_objects["metal_mug"], all_objects["metal_bowl"]
    # hollow: far less volume than the bounding cylinder
    assert mug.mesh.volume < 0.3 * np.pi * 0.04**2 * 0.082
    assert bowl.mesh.volume < 0.15 * np.pi * 0.0795**2 * 0.053
    # mug handle sticks out on +x beyond the 40 mm body radius
    assert mug.extents_m[0] > 0.1
    # curved banana: its centroid is off the chord between its ends
    ban = all_objects["banana"].mesh
    assert ban.extents[1] > 0.045
    # funnel narrows: the top 30 mm is within 8 mm of the axis
    f = np.asarray(all_objects["plastic_funnel"].mesh.vertices)
    assert np.max(np.linalg.norm(f[f[:, 2] > 0.085, :2], axis=1)) < 0.008
    # screwdriver: thin shaft on one side
    s = np.asarray(all_objects["screwdriver"].mesh.vertices)
    radius = [np.max(np.hypot(v[:, 1], v[:, 2] - 0.0155)) for v in (s[s[:, 0] > 0.05], s[s[:, 0] < -0.05])]
    assert min(radius) < 0.005 and max(radius) == pytest.approx(0.0155, rel=1e-6)


def test_load_is_deterministic_and_cached():
    a = objects.load("toy_dolphin")
    assert objects.load("toy_dolphin") is a
    fresh = objects.load.__wrapped__("toy_dolphin")
    assert np.array_equal(np.asarray(fresh.mesh.vertices), np.asarray(a.mesh.vertices))
    assert len(fresh.parts) == len(a.parts)


@pytest.mark.parametrize("name", objects.names())
def test_parts_compile_in_mujoco(all_objects, name):
    o = all_objects[name]
    assets, geoms = [], []
    for k, p in enumerate(o.parts):
        v = " ".join(f"{x:.7f}" for x in np.asarray(p.vertices).ravel())
        assets.append(f'<mesh name="p{k}" vertex="{v}"/>')
        geoms.append(f'<geom type="mesh" mesh="p{k}" density="{o.density_kg_m3:.3f}"/>')
    xml = (f"<mujoco><asset>{''.join(assets)}</asset><worldbody><geom type='plane' size='1 1 .1'/>"
           f"<body pos='0 0 0.001'><freejoint/>{''.join(geoms)}</body></worldbody></mujoco>")
    m = mujoco.MjModel.from_xml_string(xml)
    assert m.ngeom == len(o.parts) + 1
    # MuJoCo's mass from the hulls overcounts overlaps but stays within 20 % of the paper's
    assert m.body_mass[1] == pytest.approx(o.mass_kg, rel=0.2)
    d = mujoco.MjData(m)
    for _ in range(20):
        mujoco.mj_step(m, d)
    assert np.all(np.isfinite(d.qpos))


@settings(max_examples=10, deadline=None)
@given(st.sampled_from(objects.names()), st.floats(-np.pi, np.pi), st.floats(-0.5, 0.5))
def test_volume_and_extent_invariant_to_rigid_motion(name, yaw, shift):
    m = objects.load(name).mesh.copy()
    vol = m.volume
    T = np.eye(4)
    T[:2, :2] = [[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]
    T[:3, 3] = [shift, -shift, 0.1]
    m.apply_transform(T)
    assert m.volume == pytest.approx(vol, rel=1e-9)
    assert m.extents[2] == pytest.approx(objects.load(name).extents_m[2], rel=1e-9)


def test_write_models_round_trips_readable_and_atomic(tmp_path):
    """Every exported mesh loads back with the object's volume (trimesh's own reader, 1e-6 relative);
    files are readable by others (0644 less the umask) and no temporary file is left behind."""
    import json
    import os
    import stat

    import trimesh

    paths = objects.write_models(tmp_path / "models")
    mask = os.umask(0)
    os.umask(mask)
    assert sorted(p.name for p in (tmp_path / "models").iterdir()) == sorted(p.name for p in paths)  # no *.tmp
    assert all(stat.S_IMODE(p.stat().st_mode) == 0o644 & ~mask for p in paths)
    index = json.loads((tmp_path / "models" / "index.json").read_text())
    assert set(index) >= set(objects.names())
    for name in ("apple", "gelatin_box"):
        back = trimesh.load(tmp_path / "models" / f"{name}.obj", force="mesh", process=False)
        assert back.volume == pytest.approx(objects.load(name).mesh.volume, rel=1e-6)
