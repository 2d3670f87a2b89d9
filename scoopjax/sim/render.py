"""Offscreen rendering of a rollout: key-frame PNGs and a video (MP4, or GIF without ffmpeg).

The camera films the slide from the side (:func:`side_view`: perpendicular to the scoop's
heading, along the sliding plane) and every frame names its controller phase
(:func:`phase_at`) and time; key frames are named by their key frame.

Set ``MUJOCO_GL=egl`` (or ``osmesa``) before importing mujoco on a headless machine; this module
sets ``egl`` if ``MUJOCO_GL`` is unset, and if mujoco was already imported without it on a machine
with no display (so that it picked GLFW, which cannot open a window there) switches the renderer
to EGL.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from scoopjax.sim.rollout import build_model, simulate  # noqa: E402
from scoopjax.sim.scene import SimScene  # noqa: E402
from scoopjax.sim.scoring import SimResult  # noqa: E402


def _offscreen_gl() -> None:
    """Use EGL where mujoco picked GLFW (MUJOCO_GL unset at its import) on a machine with no display."""
    from mujoco.rendering.classic import gl_context, renderer

    headless = not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    if headless and getattr(getattr(gl_context, "GLContext", None), "__module__", "") == "mujoco.glfw":
        try:
            from mujoco.egl import GLContext
        except (ImportError, RuntimeError, OSError):  # no EGL either: leave mujoco's choice
            return
        gl_context.GLContext = renderer.GLContext = GLContext


_offscreen_gl()

KEYFRAMES = ("pregrasp", "slide_end", "fingers_closed", "scoop_closed", "lifted", "moved")
"""Key frames: start of the approach, end of each phase."""


SIDE_ELEVATION_DEG = -20.0
"""The side camera looks down on the slide by this much (deg; MuJoCo's elevation)."""
CAMERA_DISTANCE_M = 0.65
"""Distance from the camera to the object (m): object, scoop and palm in view at 640 × 480."""


def side_view(slide_dir, plane_normal) -> tuple[float, float]:
    """MuJoCo camera (azimuth, elevation) in degrees that films the slide from the side.

    The viewing direction is ``slide_dir × plane_normal``: perpendicular to the slide and along
    the sliding plane, so the scoop, the palm and the object are seen edge-on and the slide runs
    across the image (a table slide from beside the hand, a wall slide along the wall). From
    behind the palm, the old fixed view, the palm hid the slide.

    Args:
      slide_dir: (3,) the scoop's +x in the world (palm → tip, the sliding direction).
      plane_normal: (3,) the sliding plane's normal in the world.

    Returns:
      ``(azimuth, elevation)`` (deg); the elevation is :data:`SIDE_ELEVATION_DEG`.

    Example:
      >>> side_view([1, 0, 0], [0, 0, 1])  # slide along +x on a table: look along -y
      (-90.0, -20.0)
      >>> side_view([0, 0, -1], [0, -1, 0])  # down a wall facing -y: look along the wall, -x
      (180.0, -20.0)
    """
    v = np.cross(np.asarray(slide_dir, float), np.asarray(plane_normal, float))
    if np.linalg.norm(v[:2]) < 1e-6:  # degenerate: the old oblique view
        return -135.0, -25.0
    return float(np.degrees(np.arctan2(v[1] + 0.0, v[0]))), SIDE_ELEVATION_DEG  # + 0.0: no -180 for -0.0


def _camera(m: mujoco.MjModel, scene: SimScene, q_slide: np.ndarray) -> mujoco.MjvCamera:
    d = mujoco.MjData(m)
    d.qpos[:] = q_slide
    mujoco.mj_forward(m, d)
    slide_dir = d.xmat[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "scoop")].reshape(3, 3)[:, 0]
    cam = mujoco.MjvCamera()
    cam.lookat[:] = scene.object_center()
    cam.distance = CAMERA_DISTANCE_M
    cam.azimuth, cam.elevation = side_view(slide_dir, scene.unit_normal)
    return cam


def phase_at(times: np.ndarray, events) -> list[str]:
    """The controller phase at each time: the last ``phase_*`` event at or before it.

    Args:
      times: (T,) times (s).
      events: the rollout's ``contact_events`` (``phase_approach`` … ``phase_hold``).

    Returns:
      T phase names (``"settle"`` before the first phase event).

    Example:
      >>> from scoopjax.sim.scoring import ContactEvent
      >>> phase_at(np.array([0.0, 0.5, 1.2]), [ContactEvent("phase_approach", 0.4), ContactEvent("phase_slide", 1.0)])
      ['settle', 'approach', 'slide']
    """
    marks = sorted((e.time, e.name[len("phase_"):]) for e in events if e.name.startswith("phase_"))
    t0 = np.array([t for t, _ in marks])
    names = ["settle"] + [n for _, n in marks]
    return [names[int(np.searchsorted(t0, t, side="right"))] for t in np.asarray(times, float)]


def _label(img: np.ndarray, text: str) -> np.ndarray:
    """The frame with ``text`` in its top-left corner (white on a dark band)."""
    from PIL import Image, ImageDraw

    im = Image.fromarray(img)
    draw = ImageDraw.Draw(im)
    h = max(10, img.shape[0] // 20)
    draw.rectangle([0, 0, img.shape[1], h + 4], fill=(20, 20, 20))
    draw.text((4, 2), text, fill=(255, 255, 255))
    return np.asarray(im)


def _frames(m: mujoco.MjModel, qpos: np.ndarray, scene: SimScene, width: int, height: int,
            q_slide: np.ndarray, labels: list[str] | None = None) -> list[np.ndarray]:
    d = mujoco.MjData(m)
    cam = _camera(m, scene, q_slide)
    out = []
    with mujoco.Renderer(m, height=height, width=width) as r:
        for i, q in enumerate(qpos):
            d.qpos[:] = q
            mujoco.mj_forward(m, d)
            r.update_scene(d, camera=cam)
            img = r.render().copy()
            out.append(_label(img, labels[i]) if labels else img)
    return out


def _slide_qpos(res: SimResult) -> np.ndarray:
    """The recorded state at the start of the slide (the scoop's heading), else the first."""
    ev = {e.name: e.time for e in res.contact_events}
    t = ev.get("phase_slide", ev.get("phase_approach", 0.0))
    return res.qpos[min(int(np.searchsorted(res.times, t)), len(res.times) - 1)]


def _rollout(plan: Any, scene: SimScene, result: SimResult | None, **kw: Any) -> SimResult:
    if result is not None and result.qpos is not None:
        return result
    return simulate(plan, scene, return_qpos=True, record_every=kw.pop("record_every", 10), **kw)


def render_keyframes(plan: Any, scene: SimScene, out_dir: str | Path, *, result: SimResult | None = None,
                     width: int = 640, height: int = 480, **kw: Any) -> list[Path]:
    """Render the key frames of a rollout to PNGs.

    Args:
      plan: the plan (see ``simulate``).
      scene: the scene.
      out_dir: folder for ``00_pregrasp.png`` … ``05_moved.png`` (created).
      result: a ``SimResult`` with ``qpos`` (from ``return_qpos=True``) to reuse, else one is run.
      width, height: image size (pixels, ≤ 640 × 480 with the scene's offscreen buffer).
      **kw: forwarded to ``simulate`` (backend, physics, cfg, ...).

    Returns:
      The PNG paths.

    Example:
      >>> import tempfile
      >>> from scoopjax.sim import box_plan
      >>> scene = SimScene.box()
      >>> with tempfile.TemporaryDirectory() as d:
      ...     [p.name for p in render_keyframes(box_plan(scene), scene, d, width=64, height=48)][:2]
      ['00_pregrasp.png', '01_slide_end.png']
    """
    import imageio.v3 as iio

    res = _rollout(plan, scene, result, **kw)
    m = build_model(scene, kw.get("hand"), kw.get("physics"))
    ev = {e.name: e.time for e in res.contact_events}  # the closed loop's phase starts of this rollout
    end = float(res.times[-1])
    times = [ev.get("phase_approach", 0.0), ev.get("phase_flex", end), ev.get("phase_scoop", end),
             ev.get("phase_lift", end), ev.get("phase_move", end), end]
    idx = [min(int(np.searchsorted(res.times, t)), len(res.times) - 1) for t in times]
    imgs = _frames(m, res.qpos[idx], scene, width, height, _slide_qpos(res), list(KEYFRAMES))
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for i, (name, img) in enumerate(zip(KEYFRAMES, imgs, strict=True)):
        p = out_dir / f"{i:02d}_{name}.png"
        iio.imwrite(p, img)
        paths.append(p)
    return paths


def render_video(plan: Any, scene: SimScene, out: str | Path, *, result: SimResult | None = None, fps: int = 25,
                 width: int = 640, height: int = 480, **kw: Any) -> Path:
    """Render a rollout to a video: MP4 when imageio-ffmpeg is installed, else a GIF next to ``out``.

    Args:
      plan: the plan (see ``simulate``).
      scene: the scene.
      out: the video path (``.mp4``); without imageio-ffmpeg the suffix becomes ``.gif``.
      result: a ``SimResult`` with ``qpos`` to reuse, else one is run.
      fps: frames per second of real time (frames are sampled at that rate).
      width, height: image size (pixels).
      **kw: forwarded to ``simulate``.

    Returns:
      The path written (check its suffix).

    Example:
      >>> import tempfile
      >>> from scoopjax.sim import box_plan
      >>> scene = SimScene.box()
      >>> with tempfile.TemporaryDirectory() as d:
      ...     render_video(box_plan(scene), scene, f"{d}/grasp.mp4", fps=4, width=64, height=48).suffix in (".mp4", ".gif")
      True
    """
    import imageio.v3 as iio

    res = _rollout(plan, scene, result, **kw)
    m = build_model(scene, kw.get("hand"), kw.get("physics"))
    step = max(1, int(round((1.0 / fps) / max(float(np.median(np.diff(res.times))), 1e-9))))
    t = np.asarray(res.times)[::step]
    labels = [f"{ph}  t = {ti:.2f} s" for ph, ti in zip(phase_at(t, res.contact_events), t, strict=True)]
    imgs = _frames(m, res.qpos[::step], scene, width, height, _slide_qpos(res), labels)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        import imageio_ffmpeg  # noqa: F401

        iio.imwrite(out, np.stack(imgs), fps=fps, codec="libx264")
        return out
    except ImportError:
        gif = out.with_suffix(".gif")
        iio.imwrite(gif, np.stack(imgs), duration=1000.0 / fps, loop=0)
        return gif
