"""Tests of scoopjax.perception.sensors (depth images, intrinsics, poses, ROS bags), the noise
presets and estimate, the robust plane refit, plausibility, and the grasp command's image inputs."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from scoopjax import cli
from scoopjax.perception import noise, plausibility, rosbag, segment, sensors

K = sensors.Intrinsics(fx=300.0, fy=310.0, cx=79.5, cy=59.5, width=160, height=120)
TOL_M = 1e-9


def tilted_floor(H=120, W=160, dist=0.8, tilt=0.6, box=True):
    """Depth of a floor seen from above at an angle, optionally a 5 cm square lid on it."""
    v, u = np.mgrid[:H, :W]
    z = dist / (1 + tilt * (v - K.cy) / K.fy)
    if box:
        z = np.where((abs(u - 80) < 14) & (abs(v - 60) < 14), z - 0.05, z)
    return z


def test_back_projection_is_the_pinhole_model():
    z = np.full((120, 160), 1.5)
    P = sensors.depth_to_points(z, K)
    u, v = 100, 30
    assert np.allclose(P[v, u], [(u - K.cx) * 1.5 / K.fx, (v - K.cy) * 1.5 / K.fy, 1.5], atol=TOL_M)
    T = np.eye(4)
    T[:3, :3] = [[0, 0, 1], [-1, 0, 0], [0, -1, 0]]  # optical z forward -> world x, a camera 1 m up
    T[:3, 3] = [0, 0, 1.0]
    Pw = sensors.depth_to_points(z, K, T)
    assert np.allclose(Pw[v, u], T[:3, :3] @ P[v, u] + T[:3, 3], atol=TOL_M)


def test_depth_png_round_trip_and_scale(tmp_path):
    mm = np.array([[1000, 0], [1234, 65535]], np.uint16)
    Image.fromarray(mm).save(tmp_path / "d.png")
    Z = sensors.load_depth(tmp_path / "d.png")
    assert Z[0, 0] == 1.0 and np.isnan(Z[0, 1]) and Z[1, 0] == pytest.approx(1.234)
    assert sensors.load_depth(tmp_path / "d.png", 10000)[1, 0] == pytest.approx(0.1234)
    np.save(tmp_path / "f.npy", np.array([[0.5, np.nan], [-1.0, np.inf]]))
    Zf = sensors.load_depth(tmp_path / "f.npy")
    assert Zf[0, 0] == 0.5 and np.isnan(Zf[1]).all()


@pytest.mark.parametrize("doc, want", [
    ({"fx": 300, "fy": 310, "cx": 79.5, "cy": 59.5, "depth_scale": 1000}, (300, 310, 79.5, 59.5, 1000)),
    ({"fx": 300, "fy": 310, "x_offset": 79.5, "y_offset": 59.5}, (300, 310, 79.5, 59.5, None)),
    ({"K": [300, 0, 79.5, 0, 310, 59.5, 0, 0, 1]}, (300, 310, 79.5, 59.5, None)),
    ({"camera_info": {"P": [[300, 0, 79.5, 0], [0, 310, 59.5, 0], [0, 0, 1, 0]]}}, (300, 310, 79.5, 59.5, None)),
])
def test_intrinsics_layouts(tmp_path, doc, want):
    f = tmp_path / "k.json"
    f.write_text(json.dumps(doc))
    k, scale = sensors.load_intrinsics(f)
    assert (k.fx, k.fy, k.cx, k.cy, scale) == want


def test_ros_calibration_yaml(tmp_path):
    f = tmp_path / "camera.yaml"
    f.write_text("image_width: 160\nimage_height: 120\ncamera_matrix:\n  rows: 3\n  cols: 3\n"
                 "  data: [300.0, 0.0, 79.5, 0.0, 310.0, 59.5, 0.0, 0.0, 1.0]\n")
    k, _ = sensors.load_intrinsics(f)
    assert (k.fx, k.fy, k.cx, k.cy, k.width, k.height) == (300.0, 310.0, 79.5, 59.5, 160, 120)


@pytest.mark.parametrize("doc, match", [
    ({"fx": 300}, "no intrinsics found"),
    ({"fx": -1, "fy": 1, "cx": 0, "cy": 0}, "focal lengths must be positive"),
    ({"K": [1, 2, 3]}, "K needs 9"),
    ({"fx": "a", "fy": 1, "cx": 0, "cy": 0}, "must be a number"),
])
def test_bad_intrinsics_name_the_field(tmp_path, doc, match):
    f = tmp_path / "k.json"
    f.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=match):
        sensors.load_intrinsics(f)


def test_bad_pose_and_size_mismatch(tmp_path):
    f = tmp_path / "T.json"
    f.write_text(json.dumps([[2, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]))
    with pytest.raises(ValueError, match="not a rotation"):
        sensors.load_pose(f)
    with pytest.raises(ValueError, match="intrinsics are for 160 x 120"):
        sensors.depth_to_points(np.ones((10, 10)), K)
    Image.fromarray(np.zeros((5, 5, 3), np.uint8)).save(tmp_path / "c.png")
    with pytest.raises(ValueError, match="registered to the depth"):
        sensors.load_rgb(tmp_path / "c.png", (120, 160))


def test_crop_keeps_the_box():
    P = sensors.depth_to_points(tilted_floor(), K)
    Q = sensors.crop(P, (-0.05, 0.05, -1, 1, 0, 2))
    ok = np.isfinite(Q).all(-1)
    assert ok.any() and np.all(np.abs(Q[ok][:, 0]) <= 0.05)
    with pytest.raises(ValueError, match="no point of the scene"):
        sensors.crop(P, (5, 6, 5, 6, 5, 6))


def test_rosbag_depth_and_cloud(tmp_path):
    pytest.importorskip("rosbags")
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    Image_, Info, PC2, Field = (ts.types[n] for n in ("sensor_msgs/msg/Image", "sensor_msgs/msg/CameraInfo",
                                                      "sensor_msgs/msg/PointCloud2", "sensor_msgs/msg/PointField"))
    Header, Time = ts.types["std_msgs/msg/Header"], ts.types["builtin_interfaces/msg/Time"]
    Roi = ts.types["sensor_msgs/msg/RegionOfInterest"]
    hdr = Header(stamp=Time(sec=0, nanosec=0), frame_id="camera")
    z = tilted_floor()
    mm = np.round(z * 1000).astype("<u2")
    img = Image_(header=hdr, height=120, width=160, encoding="16UC1", is_bigendian=0, step=320,
                 data=np.frombuffer(mm.tobytes(), np.uint8))
    info = Info(header=hdr, height=120, width=160, distortion_model="plumb_bob", d=np.zeros(5),
                k=np.array([K.fx, 0, K.cx, 0, K.fy, K.cy, 0, 0, 1.0]), r=np.eye(3).ravel(),
                p=np.array([K.fx, 0, K.cx, 0, 0, K.fy, K.cy, 0, 0, 0, 1.0, 0]), binning_x=0, binning_y=0,
                roi=Roi(x_offset=0, y_offset=0, height=0, width=0, do_rectify=False))
    pts = np.random.default_rng(0).normal(size=(50, 3)).astype("<f4")
    fields = [Field(name=c, offset=4 * i, datatype=7, count=1) for i, c in enumerate("xyz")]
    pc = PC2(header=hdr, height=1, width=50, fields=fields, is_bigendian=False, point_step=12, row_step=600,
             data=np.frombuffer(pts.tobytes(), np.uint8), is_dense=True)
    bag = tmp_path / "bag"
    with Writer(bag, version=8) as w:
        for topic, msg, typ in (("/depth", img, Image_), ("/info", info, Info), ("/cloud", pc, PC2)):
            c = w.add_connection(topic, typ.__msgtype__, typestore=ts)
            w.write(c, 1, ts.serialize_cdr(msg, typ.__msgtype__))
    cap = rosbag.read_rosbag(bag)
    assert cap.intrinsics.fx == K.fx and np.allclose(cap.depth, mm / 1000.0, atol=TOL_M)
    assert np.allclose(cap.points, sensors.depth_to_points(mm / 1000.0, K), atol=1e-12)
    got = rosbag.read_rosbag(bag, cloud_topic="/cloud")
    assert np.allclose(got, pts, atol=0)


def test_noise_presets_have_their_sources():
    doc = noise.__doc__
    for name, v in noise.PRESETS.items():
        assert name in doc and 0.0005 <= v <= 0.005
    # Nguyen et al. 2012 at 0.8 m: 1.2 + 1.9 (0.8 - 0.4)^2 mm; Intel's formula for the D435 at 1 m
    assert noise.PRESETS["kinect_v1"] * 0.64 == pytest.approx(0.0012 + 0.0019 * 0.16, rel=0.01)
    assert noise.PRESETS["realsense_d435"] == pytest.approx(1.0 ** 2 * 0.08 / (640 * 0.050), rel=1e-6)


@pytest.mark.parametrize("sigma", [0.001, 0.003, 0.008])
def test_noise_estimate_recovers_the_axial_sigma(sigma):
    """A floor seen at 31° with σ = sigma · r² along the ray: the estimate within 15 %."""
    rng = np.random.default_rng(1)
    z = tilted_floor(240, 320, box=False)
    P = sensors.depth_to_points(z, sensors.Intrinsics(600.0, 620.0, 159.5, 119.5)).reshape(-1, 3)
    r = np.linalg.norm(P, axis=1)
    P = P + (P / r[:, None]) * (rng.normal(size=len(P)) * sigma * r * r)[:, None]
    est = noise.estimate_sigma_1m(np.random.default_rng(0), P, np.zeros(3))
    assert est == pytest.approx(sigma, rel=0.15)


@settings(max_examples=6, deadline=None)
@given(st.floats(0.001, 0.006), st.floats(-0.6, 0.6), st.floats(0.6, 1.2), st.integers(0, 2**16))
def test_reported_plane_stays_on_its_inliers(sigma, tilt, dist, seed):
    """The issue's property: the reported plane's median inlier distance is at most 2 σ(r), with
    noise of sigma at 1 m, a tilted table at any distance and an object on it."""
    rng = np.random.default_rng(seed)
    kk = sensors.Intrinsics(300.0, 300.0, 79.5, 59.5)
    v, u = np.mgrid[:120, :160]
    z = dist / (1 + tilt * (v - 59.5) / 300.0 + 0.5)
    z = np.where((abs(u - 80) < 14) & (abs(v - 60) < 14), z - 0.05, z)
    P = sensors.depth_to_points(z, kk).reshape(-1, 3)
    r = np.linalg.norm(P, axis=1)
    P = P + (P / r[:, None]) * (rng.normal(size=len(P)) * sigma * r * r)[:, None]
    seg = segment.segment(P.reshape(120, 160, 3), np.zeros(3), key=seed)
    for i, pl in enumerate(seg.planes):
        Q = P[seg.plane_index == i]
        rq = np.linalg.norm(Q, axis=1)
        dist_ = np.abs(Q @ pl.normal - pl.offset)
        assert np.median(dist_) <= 2 * np.median(seg.sigma_1m * rq * rq), (i, pl.kind)


def test_plausibility_rejects_the_issues_junk():
    rng = np.random.default_rng(0)
    obj = rng.uniform([-0.04, -0.04, 0.0], [0.04, 0.04, 0.08], (600, 3))
    n = [0, 0, 1.0]
    assert plausibility.check_points(obj, n, 0.0) is None
    assert "too few points" in plausibility.check_points(obj[:20], n, 0.0)
    assert "larger than the hand" in plausibility.check_points(obj * [5, 1, 1], n, 0.0)  # a 0.4 m blob
    assert "not touching" in plausibility.check_points(obj + [0, 0, 0.2], n, 0.0)
    assert "too flat" in plausibility.check_points(obj * [1, 1, 0.05], n, 0.0)
    assert "cut by the plane" in plausibility.check_points(obj - [0, 0, 0.04], n, 0.0)


def _write_capture(tmp_path, z):
    Image.fromarray(np.round(z * 1000).astype(np.uint16)).save(tmp_path / "d.png")
    (tmp_path / "k.json").write_text(json.dumps({"fx": K.fx, "fy": K.fy, "cx": K.cx, "cy": K.cy}))
    return str(tmp_path / "d.png"), str(tmp_path / "k.json")


def test_grasp_command_image_errors_and_no_grasp(tmp_path, capsys):
    d, k = _write_capture(tmp_path, tilted_floor())
    assert cli.main(["grasp", "--depth", d]) == cli.EXIT_BAD_INPUT
    assert "--depth and --intrinsics go together" in capsys.readouterr().err
    (tmp_path / "bad.json").write_text("{}")
    assert cli.main(["grasp", "--depth", d, "--intrinsics", str(tmp_path / "bad.json")]) == cli.EXIT_BAD_INPUT
    assert "no intrinsics found" in capsys.readouterr().err
    assert cli.main(["grasp", "--depth", d, "--intrinsics", k, "--noise", "lidar"]) == cli.EXIT_BAD_INPUT
    assert "noise preset 'lidar' is unknown" in capsys.readouterr().err
    assert cli.main(["grasp", "--depth", d, "--intrinsics", k, "--target", "5", "110", "--json", ""]) == cli.EXIT_NO_GRASP
    assert "NO GRASP FOUND (the target point is on plane 0, not on an object" in capsys.readouterr().out  # a floor pixel
    assert cli.main(["grasp", "--depth", d, "--intrinsics", k, "--target", "900", "5"]) == cli.EXIT_BAD_INPUT
    assert "outside the 160 x 120 image" in capsys.readouterr().err
    assert cli.main(["grasp", "--depth", d, "--intrinsics", k, "--target-id", "7"]) == cli.EXIT_BAD_INPUT
    assert "no object cluster 7" in capsys.readouterr().err
    # a 5 cm lid seen only from above, floating: not touching the floor it is seen against
    z = tilted_floor()
    v, u = np.mgrid[:120, :160]
    z = np.where((abs(u - 80) < 14) & (abs(v - 60) < 14), z - 0.2, z)
    d, k = _write_capture(tmp_path, z)
    out = tmp_path / "g.json"
    assert cli.main(["grasp", "--depth", d, "--intrinsics", k, "--json", str(out), "--png", ""]) == cli.EXIT_NO_GRASP
    assert "NO GRASP FOUND" in capsys.readouterr().out
    assert json.loads(out.read_text())["grasp_found"] is False


def test_instance_masks_from_another_segmenter():
    """Ground-truth labels as instance masks: the target is that instance, with the synthetic
    suites' recall and precision; dilated by a pixel onto the table and wall (a segmenter's masks
    bleed), precision stays above 0.9 (the plane patches take their points back)."""
    import jax
    from scipy import ndimage

    from scoopjax.data import synthetic as scene

    spec = scene.wall_scene("pasta_pack")
    c = scene.render(jax.random.key(1), spec, spec.camera(320, 240), scene.DepthNoise(sigma_1m=0.002, outlier_fraction=0.05))
    truth = c.labels == scene.Label.TARGET
    kw = dict(axis=c.camera.T_world_camera[:3, 2], up=(0, 0, 1), key=1)
    seg = segment.segment(c.points, c.viewpoint, instances=truth.astype(int) * 3, **kw)  # instance 3: id 2
    assert seg.target_id == 2 and len(seg.objects) == 3
    recall, precision = segment.object_metrics(seg, c.labels, c.outlier)
    assert recall >= 0.95 and precision >= 0.95, (recall, precision)
    assert sorted(p.kind for p in seg.candidates) == ["table", "wall"]
    bled = segment.segment(c.points, c.viewpoint, instances=ndimage.binary_dilation(truth).astype(int), **kw)
    recall, precision = segment.object_metrics(bled, c.labels, c.outlier)
    assert recall >= 0.95 and precision >= 0.9, (recall, precision)
    with pytest.raises(ValueError, match="instances must be integer labels"):
        segment.segment(c.points, c.viewpoint, instances=np.zeros(5, int))
