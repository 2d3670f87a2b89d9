"""Tests of scoopjax.perception.segment on synthetic Kinect-like scenes (σ = 2 mm at 1 m, 5 % outliers)."""

from __future__ import annotations

import jax
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scoopjax.data import objects
from scoopjax.data import synthetic as scene
from scoopjax.perception import segment

NOISE = scene.DepthNoise(sigma_1m=0.002, outlier_fraction=0.05)  # the test noise
RES = (320, 240)  # test resolution (the 640 × 480 path is exercised once below and in the benchmark)
MIN_RECALL = 0.95  # the acceptance figures
MIN_PRECISION = 0.95
MAX_NORMAL_ERR_DEG = 1.0
SEED = 1

SCENES = {"table": scene.table_scene, "wall": scene.wall_scene, "object": scene.object_scene,
          "box": scene.box_scene}

# Known limitations at the test seed, kept visible as strict xfails (a fix makes them fail loudly).
KNOWN_MASK_FAILURES: dict[tuple[str, str], str] = {}
"""Why these cases are known failures (strict xfail: a fix makes them pass and fail); none at present."""
KNOWN_CANDIDATE_FAILURES: dict[tuple[str, str], str] = {}


def cases(table):
    out = []
    for name in objects.names():
        for kind in SCENES:
            if kind == "object" and name == "cracker_box":
                continue  # the cracker box is the other object of that scene
            marks = [pytest.mark.xfail(strict=True, reason=table[(name, kind)])] if (name, kind) in table else []
            out.append(pytest.param(name, kind, marks=marks, id=f"{name}-{kind}"))
    return out


_CACHE: dict = {}


def rendered(name, kind, gap=0.0, res=RES):
    k = (name, kind, gap, res)
    if k not in _CACHE:
        spec = SCENES[kind](name, gap=gap) if kind != "table" else SCENES[kind](name)
        c = scene.render(jax.random.key(SEED), spec, spec.camera(*res), NOISE)
        _CACHE[k] = (spec, c, segment.segment_scene(c, key=SEED))
    return _CACHE[k]


def angle_deg(a, b):
    return float(np.degrees(np.arccos(np.clip(np.dot(a, b), -1.0, 1.0))))


@pytest.mark.parametrize(("name", "kind"), cases(KNOWN_MASK_FAILURES))
def test_object_recall_precision_and_plane_normals(name, kind):
    spec, c, seg = rendered(name, kind)
    recall, precision = segment.object_metrics(seg, c.labels, c.outlier)
    assert recall >= MIN_RECALL and precision >= MIN_PRECISION, (recall, precision)
    # every ground-truth plane the target touches is detected with a normal within 1°
    for tp in spec.planes:
        if tp.touches:
            err = min(angle_deg(p.normal, tp.normal) + 1e3 * (abs(p.offset - tp.offset) > 0.01) for p in seg.planes)
            assert err <= MAX_NORMAL_ERR_DEG, tp.name


@pytest.mark.parametrize(("name", "kind"), cases(KNOWN_CANDIDATE_FAILURES))
def test_candidates_are_the_touched_planes(name, kind):
    spec, _, seg = rendered(name, kind)
    got = sorted((tuple(np.round(p.normal, 2) + 0.0), round(p.offset, 2) + 0.0) for p in seg.candidates)
    want = sorted((tuple(np.round(tp.normal, 2) + 0.0), round(tp.offset, 2) + 0.0) for tp in spec.planes if tp.touches)
    assert got == want


@pytest.mark.parametrize("name", objects.names())
def test_wall_is_no_candidate_when_the_object_stands_off(name):
    spec, _, seg = rendered(name, "wall", gap=0.06)
    assert any(angle_deg(p.normal, (0, -1, 0)) < MAX_NORMAL_ERR_DEG for p in seg.planes), "wall not detected"
    assert not any(angle_deg(p.normal, (0, -1, 0)) < 10 for p in seg.candidates)
    assert any(angle_deg(p.normal, (0, 0, 1)) < MAX_NORMAL_ERR_DEG for p in seg.candidates)


def test_full_resolution_scene():
    spec, c, seg = rendered("pasta_pack", "wall", res=(640, 480))
    assert seg.object_mask.shape == (640 * 480,)
    recall, precision = segment.object_metrics(seg, c.labels, c.outlier)
    assert recall >= MIN_RECALL and precision >= MIN_PRECISION
    assert len(seg.candidates) == 2


def test_unorganised_cloud_gives_the_same_object():
    spec, c, seg = rendered("banana", "table", res=(160, 120))
    pts = c.points.reshape(-1, 3)
    ok = np.all(np.isfinite(pts), axis=1)
    seg2 = segment.segment(pts[ok], c.viewpoint, axis=c.camera.T_world_camera[:3, 2], key=SEED,
                           config=segment.SegmentConfig(sigma_1m=segment.SYNTHETIC_SIGMA_1M))
    truth = (c.labels.ravel()[ok] == scene.Label.TARGET) & ~c.outlier.ravel()[ok]
    tp = np.sum(seg2.object_mask & truth)
    assert tp / truth.sum() >= MIN_RECALL and tp / seg2.object_mask.sum() >= MIN_PRECISION


def test_caller_can_choose_the_cluster():
    """In Experiment 3a the caller may ask for the cracker box's cluster instead of the target."""
    spec, c, _ = rendered("gelatin_box", "object")
    seg = segment.segment_scene(c, target=(0.0, 0.06, 0.21), key=SEED)
    lab = c.labels.ravel()[seg.object_mask]
    assert np.mean(lab == scene.Label.OTHER) > 0.9


@settings(max_examples=4, deadline=None)
@given(st.floats(-np.pi, np.pi), st.floats(-np.pi / 2, np.pi / 2), st.floats(-1.0, 1.0))
def test_segmentation_invariant_to_a_rigid_motion(yaw, pitch, shift):
    spec, c, seg = rendered("metal_mug", "wall", res=(160, 120))
    cz, sz, cp, spi = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch)
    R = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]]) @ np.array([[cp, 0, spi], [0, 1, 0], [-spi, 0, cp]])
    t = np.array([shift, -shift, 0.5 * shift])
    moved = c.points @ R.T + t
    axis = R @ c.camera.T_world_camera[:3, 2]
    # the same noise figure segment_scene used (the estimate is tested on real captures)
    cfg = segment.SegmentConfig(sigma_1m=segment.SYNTHETIC_SIGMA_1M)
    seg2 = segment.segment(moved, R @ c.viewpoint + t, axis=axis, key=SEED, config=cfg)
    agree = np.mean(seg2.object_mask == seg.object_mask)
    assert agree > 0.999
    assert len(seg2.candidates) == len(seg.candidates)
    for a in seg.candidates:  # each plane found again, moved with the cloud
        assert min(angle_deg(R @ a.normal, q.normal) for q in seg2.candidates) < 0.1


CANDIDATE_KINDS = {"table": ["table"], "wall": ["table", "wall"], "object": ["object_face", "table"],
                   "box": ["box_floor", "box_wall"]}
"""The kinds of the touched planes in each scene: the table, the wall, the other object's face, the
box floor and its far wall."""


@pytest.mark.parametrize(("name", "kind"), [
    pytest.param(n, k, id=f"{n}-{k}") for n in ("apple", "pasta_pack", "screwdriver") for k in SCENES])
def test_candidate_kinds(name, kind):
    _, _, seg = rendered(name, kind)
    assert sorted(p.kind for p in seg.candidates) == CANDIDATE_KINDS[kind]
    assert all(p.evidence for p in seg.candidates)
    assert not any(p.evidence for p in seg.planes if not p.touches)


def test_hidden_contacts_have_their_evidence():
    """Contacts the camera cannot see: the apple's resting point in the box, the funnel's rim at the wall."""
    _, _, seg = rendered("apple", "box")
    floor = [p for p in seg.candidates if p.kind == "box_floor"]
    assert len(floor) == 1 and floor[0].evidence == "support"
    _, _, seg = rendered("plastic_funnel", "wall")
    wall = [p for p in seg.candidates if p.kind == "wall"]
    assert len(wall) == 1 and wall[0].evidence == "hidden side" and wall[0].hidden_contact_points >= 5


def test_plane_cutting_the_object_is_no_candidate():
    """The chips can stands taller than the open box: the rim's plane cuts it and is not touched."""
    _, _, seg = rendered("chips_can", "box")
    rim = [p for p in seg.planes if angle_deg(p.normal, (0, 0, 1)) < MAX_NORMAL_ERR_DEG and abs(p.offset - 0.15) < 0.01]
    assert rim and rim[0].gap < 0 and not rim[0].touches


def test_bad_input_is_a_clear_error():
    cam_pos = np.zeros(3)
    with pytest.raises(ValueError, match="empty cloud"):
        segment.segment(np.zeros((0, 3)), cam_pos)
    with pytest.raises(ValueError, match="all NaN"):
        segment.segment(np.full((12, 16, 3), np.nan), cam_pos)
    with pytest.raises(ValueError, match="must be"):
        segment.segment(np.zeros((10, 2)), cam_pos)
    with pytest.raises(ValueError, match="up must be"):
        segment.segment(np.zeros((10, 3)), cam_pos, up=(0.0, 0.0, 0.0))
    rng = np.random.default_rng(0)
    blob = rng.normal(size=(3000, 3)) * 0.1 + [0, 0, 1.0]  # a cloud of points, no plane in it
    with pytest.raises(ValueError, match="no plane found"):  # at a named noise figure (a sensor's)
        segment.segment(blob, cam_pos, config=segment.SegmentConfig(sigma_1m=segment.SYNTHETIC_SIGMA_1M))
    with pytest.raises(ValueError, match="noise preset 'lidar' is unknown"):
        segment.segment(blob, cam_pos, config=segment.SegmentConfig(noise="lidar"))
    # a scene that is only a table: a plane, but no object
    spec = scene.table_scene("apple")
    empty = scene.SceneSpec("table", "none", np.eye(4), spec.bodies[:1], spec.planes, spec.eye, spec.look_at)
    c = scene.render(jax.random.key(0), empty, empty.camera(80, 60), None)
    with pytest.raises(ValueError, match="no object cluster"):
        segment.segment_scene(c)


def test_settings_have_one_home_each_documented_with_units():
    """Every setting is one field of one group of ``perception.config``, with a docstring naming its unit."""
    import ast
    import dataclasses
    import pathlib

    from scoopjax.perception import config

    tree = ast.parse(pathlib.Path(config.__file__).read_text(encoding="utf-8"))
    docs = {}
    for cls in (n for n in tree.body if isinstance(n, ast.ClassDef)):
        body = cls.body
        for a, b in zip(body, body[1:] + [None], strict=True):
            if isinstance(a, ast.AnnAssign):
                doc = b.value.value if isinstance(b, ast.Expr) and isinstance(b.value, ast.Constant) else ""
                docs[(cls.name, a.target.id)] = doc
    groups = {f.name: f.default_factory for f in dataclasses.fields(config.SegmentConfig)
              if f.default_factory is not dataclasses.MISSING}
    assert set(groups) == {"planes", "clusters", "target", "edges", "contact", "hidden_side"}
    seen: dict[str, str] = {}
    for cls in (config.SegmentConfig, *groups.values()):
        for f in dataclasses.fields(cls):
            if f.name in groups:
                continue
            assert f.name not in seen, f"{f.name} in {seen.get(f.name)} and {cls.__name__}"
            seen[f.name] = cls.__name__
            doc = docs[(cls.__name__, f.name)]
            unit = any(u in doc for u in ("(m", "m)", "metres", "count", "fraction", "σ", "degrees", "share",
                                          "dimensionless", "sensor"))
            assert doc and (unit or doc.startswith("...")), f"{cls.__name__}.{f.name}: no unit in {doc!r}"
    assert len(seen) == 42  # the 42 settings of the flat SegmentConfig before the grouping


def test_the_plane_threshold_is_planes_k_sigma():
    """A sheet 2.8 mm above a table is off the table's band at k_sigma = 3 and in it at 5, as the
    threshold k · σ(r) + min_thr says (σ(r) = 1 mm · r², r = 0.64–0.70 m: 2.2–2.5 mm and 3.0–3.4 mm)."""
    from scoopjax.perception.config import PlaneConfig

    g = np.arange(-0.3, 0.3001, 0.01)
    table = np.stack(np.meshgrid(g, g, [0.0]), -1).reshape(-1, 3)
    s = np.arange(-0.03, 0.0301, 0.01)
    cube = np.concatenate([np.stack(np.meshgrid(s, s, [0.06]), -1).reshape(-1, 3)]
                          + [np.stack(np.meshgrid(s, [y], s[1:] + 0.03), -1).reshape(-1, 3) for y in (-0.03, 0.03)]
                          + [np.stack(np.meshgrid([x], s, s[1:] + 0.03), -1).reshape(-1, 3) for x in (-0.03, 0.03)])
    q = np.arange(0.15, 0.2501, 0.01)
    sheet = np.stack(np.meshgrid(q, -q, [0.0028]), -1).reshape(-1, 3)  # on the camera's side
    table = table[~((table[:, 0] > 0.145) & (table[:, 1] < -0.145) & (table[:, 0] < 0.255) & (table[:, 1] > -0.255))]
    P = np.concatenate([table, cube, sheet])
    vp = np.array([0.0, -0.4, 0.6])
    on_sheet = slice(len(table) + len(cube), None)
    r = np.linalg.norm(sheet - vp, axis=1)
    for k, expect_table in ((3.0, False), (5.0, True)):
        thr = k * 0.001 * r * r + PlaneConfig().min_thr  # the band's half-width at the sheet (m)
        assert np.all((thr > 0.0028) == expect_table)  # the reference, apart from the segmentation
        cfg = segment.SegmentConfig(sigma_1m=0.001, planes=PlaneConfig(k_sigma=k))
        seg = segment.segment(P, vp, up=(0, 0, 1), key=0, config=cfg)
        table_i = [i for i, p in enumerate(seg.planes) if p.kind == "table"]
        assert len(table_i) == 1
        assert np.all((seg.plane_index[on_sheet] == table_i[0]) == expect_table), k
