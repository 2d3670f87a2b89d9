"""Videos film the slide from the side and name the phase in every frame (issue 28: GIFs filmed from
behind the palm, so the slide was hidden)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scoopjax.sim import SimScene, box_plan, render
from scoopjax.sim.scoring import ContactEvent

SIDE_TOL = 1e-6


def _forward(az_deg: float, el_deg: float) -> np.ndarray:
    """MuJoCo's free-camera viewing direction for an azimuth and elevation (independent formula)."""
    a, e = np.radians(az_deg), np.radians(el_deg)
    return np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])


@settings(max_examples=50, deadline=None)
@given(heading=st.floats(-np.pi, np.pi), wall=st.booleans())
def test_the_side_view_is_perpendicular_to_the_slide_and_along_the_plane(heading, wall):
    if wall:  # a wall facing -y; the scoop heads down it, turned by `heading` within the wall
        n = np.array([0.0, -1.0, 0.0])
        s = np.array([np.sin(heading) * 0.3, 0.0, -1.0])
    else:
        n = np.array([0.0, 0.0, 1.0])
        s = np.array([np.cos(heading), np.sin(heading), 0.0])
    s /= np.linalg.norm(s)
    az, el = render.side_view(s, n)
    f = _forward(az, 0.0)  # horizontal part of the view
    v = np.cross(s, n)
    assert abs(f[:2] @ v[:2] / np.linalg.norm(v[:2]) - 1.0) <= SIDE_TOL  # along slide x normal
    assert abs(f @ n) <= SIDE_TOL  # along the plane: the scoop is seen edge-on
    if not wall:
        assert abs(f @ s) <= SIDE_TOL  # a table slide runs across the image
    assert el == render.SIDE_ELEVATION_DEG


def test_phase_at_is_the_last_phase_event():
    ev = [ContactEvent("phase_slide", 1.0), ContactEvent("scoop_object", 1.1), ContactEvent("phase_approach", 0.4)]
    assert render.phase_at(np.array([0.0, 0.4, 0.99, 1.0, 5.0]), ev) == ["settle", "approach", "approach", "slide",
                                                                         "slide"]


def test_video_frames_are_labelled_and_filmed_from_the_side(tmp_path):
    iio = pytest.importorskip("imageio.v3")
    sc = SimScene.box()
    res = render.simulate(box_plan(sc), sc, return_qpos=True, record_every=10)
    gif = render.render_video(box_plan(sc), sc, tmp_path / "v.gif", result=res, fps=4, width=160, height=120)
    frames = iio.imread(gif)
    assert frames.ndim == 4 and len(frames) >= 4
    band = frames[:, :6, :, :].astype(int)  # the label band: dark, with white text in every frame
    assert (band.mean(axis=(1, 2, 3)) < 80).all()
    assert ((band.max(axis=-1) > 200).reshape(len(frames), -1).any(axis=1)).all()
    # the camera's horizontal view is perpendicular to the scoop's heading at the slide
    m = render.build_model(sc)
    cam = render._camera(m, sc, render._slide_qpos(res))
    import mujoco

    d = mujoco.MjData(m)
    d.qpos[:] = render._slide_qpos(res)
    mujoco.mj_forward(m, d)
    s = d.xmat[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "scoop")].reshape(3, 3)[:, 0]
    f = _forward(cam.azimuth, 0.0)
    s_h = s[:2] / np.linalg.norm(s[:2])
    assert abs(f[:2] @ s_h) <= 1e-6
