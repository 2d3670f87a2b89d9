"""Offscreen rendering of a rollout: key-frame PNGs and a video (MP4, or GIF without ffmpeg).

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


def _camera(scene: SimScene) -> mujoco.MjvCamera:
    cam = mujoco.MjvCamera()
    cam.lookat[:] = scene.object_center() + np.array([-0.05, 0.05, 0.05])
    cam.distance, cam.azimuth, cam.elevation = 0.65, -135.0, -25.0
    return cam


def _frames(m: mujoco.MjModel, qpos: np.ndarray, scene: SimScene, width: int, height: int) -> list[np.ndarray]:
    d = mujoco.MjData(m)
    cam = _camera(scene)
    out = []
    with mujoco.Renderer(m, height=height, width=width) as r:
        for q in qpos:
            d.qpos[:] = q
            mujoco.mj_forward(m, d)
            r.update_scene(d, camera=cam)
            out.append(r.render().copy())
    return out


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
    imgs = _frames(m, res.qpos[idx], scene, width, height)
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
    imgs = _frames(m, res.qpos[::step], scene, width, height)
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
