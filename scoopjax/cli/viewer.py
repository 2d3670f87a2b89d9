"""Interactive 3D viewer of a plan in the browser (``scoopjax view PLAN.json``; extra ``viewer``: viser).

The page shows the object cloud, the sliding plane, the obstacle planes, the hand at the
pre-grasp pose with its closed fingers, and the contacts. Five sliders over x = [θR, θL, d, γ, α]
(deg, deg, mm, deg, deg) re-evaluate the grasp model at every change (``scoopjax.evaluate``: the
first change compiles it, later ones take milliseconds) and show the fitness, GII,
A_scoop/A_tot, feasibility, the contacts and whether the model finds a grasp. When the object
is a mesh file (any mesh, in any frame), a button executes the current x in C MuJoCo (the mesh is
decomposed by CoACD on the first click, then cached) and a time slider plays the execution back
(the hand frame and the object, over time), drawn in the plan's frame. The page opens with the
camera fitted to the object and the hand (seen from the side of the slide, 30° above the plane).

The server listens on 127.0.0.1 only (this machine); ``host`` (``scoopjax view --host ADDR``)
exposes it on another address, with a warning: anyone who reaches the page can see the object
and start simulations on this machine. To view it from another computer, forward the port
through SSH instead: ``ssh -N -L 8080:localhost:8080 USER@THIS_MACHINE``, then open
http://localhost:8080 there (docs/security.md).

Host-side only; SI units inside, degrees and millimetres on the sliders (labelled).

Example:
  >>> v = Viewer(np.zeros((40, 3)) + [0.0, 0.0, 0.02], example_plan(), start_server=False)
  >>> round(v.x_display()["d (mm)"], 1), v.metrics["grasp_found"]
  (20.0, False)
"""

from __future__ import annotations

import sys
import threading
import time
from types import SimpleNamespace
from typing import Any

import numpy as np

from scoopjax.io import is_loopback

SLIDERS = (("θR (deg)", -180.0, 0.0, 0.5), ("θL (deg)", 0.0, 180.0, 0.5), ("d (mm)", 0.0, 80.0, 0.5),
           ("γ (deg)", -180.0, 180.0, 1.0), ("α (deg)", -20.0, 20.0, 0.5))
"""Label, lower and upper bound (the default bounds of x, in degrees and mm) and step of each slider."""
_TO_SI = np.array([np.pi / 180, np.pi / 180, 1e-3, np.pi / 180, np.pi / 180])
DEFAULT_HOST = "127.0.0.1"
"""The viewer's default address: this machine only."""
VIEW_ELEVATION_DEG = 30.0
"""Elevation of the initial camera above the sliding plane (deg), beside the slide."""
VIEW_MARGIN = 1.15
"""The initial view's distance over the one at which the bounding sphere just fills the field of view."""


def exposure_warning(host: str, port: int) -> str | None:
    """The warning line for a server on ``host`` (None on a loopback address).

    Example:
      >>> exposure_warning("127.0.0.1", 8080) is None
      True
      >>> exposure_warning("0.0.0.0", 8080)[:68]
      'scoopjax view: warning: serving on 0.0.0.0:8080 (every interface of '
    """
    if is_loopback(host):
        return None
    where = "every interface of this machine" if host in ("0.0.0.0", "::", "") else "a network address"
    return (f"scoopjax view: warning: serving on {host}:{port} ({where}): anyone who can reach it can see the object, "
            "move the sliders and run simulations on this machine; prefer the default 127.0.0.1 and an SSH tunnel "
            f"(ssh -N -L {port}:localhost:{port} USER@THIS_MACHINE)")


def fit_view(points: Any, up: Any, side: Any = None, fov: float = np.radians(75.0),
             elevation_deg: float = VIEW_ELEVATION_DEG, margin: float = VIEW_MARGIN) -> tuple[np.ndarray, np.ndarray]:
    """A camera position and target that frame ``points`` (their bounding sphere fills the view).

    Args:
      points: (M, 3) what must be seen (m).
      up: (3,) the up direction (the sliding plane's normal).
      side: (3,) the direction the camera looks from, projected on the plane (default: any
        direction in the plane); the viewer passes the side of the slide.
      fov: the camera's vertical field of view (rad; viser's default 75°).
      elevation_deg: the camera's elevation above the plane (deg).
      margin: distance factor over the just-fitting one (> 1 leaves a border).

    Returns:
      ``(position, look_at)``, (3,) each, in the points' frame (m).

    Example:
      >>> pos, at = fit_view(np.array([[0.0, 0, 0], [0.1, 0, 0]]), up=[0, 0, 1], side=[0, -1, 0])
      >>> at.round(3).tolist(), round(float(np.linalg.norm(pos - at)), 3)
      ([0.05, 0.0, 0.0], 0.094)
    """
    P = np.asarray(points, np.float64).reshape(-1, 3)
    lo, hi = P.min(0), P.max(0)
    centre = (lo + hi) / 2
    radius = max(float(np.linalg.norm(P - centre, axis=1).max()), 1e-3)
    n = np.asarray(up, np.float64)
    n = n / np.linalg.norm(n)
    s_ = np.asarray(side if side is not None else np.cross(n, [1.0, 0, 0] if abs(n[0]) < 0.9 else [0, 1.0, 0]),
                    np.float64)
    s_ = s_ - (s_ @ n) * n
    if np.linalg.norm(s_) < 1e-9:
        s_ = np.cross(n, [1.0, 0, 0] if abs(n[0]) < 0.9 else [0, 1.0, 0])
    s_ = s_ / np.linalg.norm(s_)
    e = np.radians(elevation_deg)
    direction = np.cos(e) * s_ + np.sin(e) * n
    dist = margin * radius / np.sin(fov / 2)
    return centre + dist * direction, centre


def example_plan() -> dict:
    """A plan dict for examples and tests: H 100 mm behind an object at the origin, d = 20 mm.

    Example:
      >>> d = example_plan(); d["x"], d["grasp_found"]
      ([-0.5, 0.5, 0.02, 0.0, 0.0], False)
    """
    T = np.eye(4)
    T[0, 3] = -0.1
    return {"x": [-0.5, 0.5, 0.02, 0.0, 0.0], "T_world_hand": T.tolist(), "plane_normal": [0.0, 0.0, 1.0],
            "finger_q_deg": np.zeros((2, 4)).tolist(), "fitness": 0.0, "gii": 0.0, "area_ratio": 0.0,
            "feasible": False, "grasp_found": False, "no_grasp_reason": "infeasible", "contact_points_m": [],
            "contact_kinds": []}


class Viewer:
    """A viser server showing one plan, with sliders over x that re-evaluate the model.

    Args:
      cloud: (M, 3) object points in the world (m).
      plan: the plan's JSON dict (``Plan.to_dict()``).
      obstacles: optional (K, 4) obstacle planes [n, c] in the world.
      plane_offset: the plan's plane offset (m), or None (the lowest point along the normal).
      reference_axis: (3,) the plan's γ = 0 axis, or None.
      scene: optional ``SimScene`` for the simulate button and playback, in the plan's frame; or a
        function returning ``(SimScene, T_sim_plan)`` (e.g. ``scene_from_mesh`` of the object's
        mesh), called on the first click, whose (4, 4) rigid motion takes the plan's frame to
        the simulator's (the playback is drawn back in the plan's frame).
      config: ``ModelConfig`` of the evaluations (default ``ModelConfig()``).
      port: the HTTP port (viser moves on if it is taken).
      host: the address to listen on (default 127.0.0.1: this machine only; see
        :func:`exposure_warning`).
      start_server: False builds the state without a server (tests, doctests).

    Example:
      >>> v = Viewer(np.zeros((40, 3)), example_plan(), start_server=False)
      >>> sorted(v.x_display())[:2], v.server is None
      (['d (mm)', 'α (deg)'], True)
    """

    def __init__(self, cloud: Any, plan: dict, *, obstacles: Any = None, plane_offset: float | None = None,
                 reference_axis: Any = None, scene: Any = None, config: Any = None, port: int = 8080,
                 host: str = DEFAULT_HOST, start_server: bool = True):
        self.cloud = np.asarray(cloud, np.float64)
        self.plan = dict(plan)
        self.normal = np.asarray(plan["plane_normal"], np.float64)
        self.obstacles = None if obstacles is None else np.atleast_2d(np.asarray(obstacles, np.float64))
        self.plane_offset = plane_offset
        self.reference_axis = reference_axis
        self.scene = None if callable(scene) else scene
        self._scene_factory = scene if callable(scene) else None
        self.T_sim = np.eye(4)
        """(4, 4) rigid motion from the plan's frame to the simulator's (identity for a given scene)."""
        self.config = config
        self.x = np.asarray(plan["x"], np.float64)
        self.metrics = self._metrics_from_plan(plan)
        self.geometry = SimpleNamespace(x=self.x, q=np.radians(np.asarray(plan.get("finger_q_deg", np.zeros((2, 4))))),
                                        T_world_hand=np.asarray(plan["T_world_hand"], np.float64),
                                        contact_points=np.asarray(plan.get("contact_points_m", []), np.float64).reshape(-1, 3))
        """The hand drawn on the page: ``x`` (SI), finger joints ``q`` (2, 4) rad, ``T_world_hand`` (4, 4)
        m, ``contact_points`` (K, 3) m (``viz.hand_geometry_world``'s input)."""
        self._lock = threading.Lock()
        self.server = None
        self.result = None
        if start_server:
            self._start(port, host)

    @staticmethod
    def _metrics_from_plan(d: dict) -> dict:
        return {k: d.get(k) for k in ("fitness", "gii", "area_ratio", "feasible", "grasp_found", "no_grasp_reason",
                                      "contact_kinds")}

    def x_display(self) -> dict[str, float]:
        """The current x in the sliders' units (deg, deg, mm, deg, deg), by slider label.

        Returns:
          dict label → value.

        Example:
          >>> Viewer(np.zeros((40, 3)), example_plan(), start_server=False).x_display()["θR (deg)"] < 0
          True
        """
        return {s[0]: float(v / k) for s, v, k in zip(SLIDERS, self.x, _TO_SI, strict=True)}

    def evaluate(self, x: Any) -> dict:
        """Re-evaluate the model at ``x`` (SI) and update the state the page shows.

        Args:
          x: (5,) [θR, θL, d, γ, α] (rad, rad, m, rad, rad).

        Returns:
          The metrics: ``fitness``, ``gii``, ``area_ratio``, ``feasible``, ``grasp_found``,
          ``no_grasp_reason``, ``contact_kinds``.

        Example:
          >>> v = Viewer(np.zeros((40, 3)), example_plan(), start_server=False)
          >>> callable(v.evaluate)  # a call compiles the model (~15 s): see tests/test_viewer.py
          True
        """
        import scoopjax
        from scoopjax.model.results import contact_names

        x = np.asarray(x, np.float64)
        r = scoopjax.evaluate(x, self.cloud, self.normal, config=self.config, plane_offset=self.plane_offset,
                              reference_axis=self.reference_axis,
                              obstacles=None if self.obstacles is None else self.obstacles)
        mask = np.asarray(r.contact_mask, bool)
        names = contact_names(np.asarray(r.q).shape[-1])
        n_f = 2 * np.asarray(r.q).shape[-1]
        feasible, fit = bool(r.feasible), float(r.fitness)
        finger = bool(mask[:n_f].any())
        found = feasible and fit > 0 and finger
        reason = "" if found else ("infeasible" if not feasible else "no finger contact" if not finger else "zero fitness")
        self.x = x
        self.metrics = {"fitness": fit, "gii": float(r.gii), "area_ratio": float(r.area_ratio), "feasible": feasible,
                        "grasp_found": found, "no_grasp_reason": reason,
                        "contact_kinds": [names[i] for i in np.flatnonzero(mask)]}
        self.geometry = SimpleNamespace(x=x, q=np.asarray(r.q, np.float64), T_world_hand=np.asarray(r.T_world_hand, np.float64),
                                        contact_points=np.asarray(r.contact_points, np.float64)[mask])
        self._draw_hand()
        return self.metrics

    # ---------------------------------------------------------------------------- drawing

    def view(self) -> tuple[np.ndarray, np.ndarray]:
        """The initial camera: ``(position, look_at)`` (m, the plan's frame) framing the object and
        the hand, from the side of the slide, :data:`VIEW_ELEVATION_DEG` above the plane.

        Example:
          >>> v = Viewer(np.random.default_rng(0).normal(size=(40, 3)) * 0.02, example_plan(), start_server=False)
          >>> pos, at = v.view()
          >>> bool(np.linalg.norm(pos - at) < 0.5)  # a hand's size away, not viser's default 5 m
          True
        """
        from scoopjax import viz

        g = viz.hand_geometry_world(self.geometry)
        pts = np.concatenate([self.cloud, g["scoop"], g["palm"], np.asarray(g["fingers"]).reshape(-1, 3)])
        n = self.normal / np.linalg.norm(self.normal)
        slide = np.asarray(self.geometry.T_world_hand, np.float64)[:3, 0]  # the hand's x axis: the slide
        side = np.cross(n, slide)
        return fit_view(pts, n, side if np.linalg.norm(side) > 1e-6 else None)

    def _start(self, port: int, host: str = DEFAULT_HOST) -> None:
        try:
            import viser
        except ImportError:
            raise ValueError('scoopjax view needs viser: pip install "scoopjax[viewer]"') from None
        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        s = self.server
        n = self.normal / np.linalg.norm(self.normal)
        s.scene.set_up_direction(tuple(float(c) for c in n))
        pos, at = self.view()
        s.initial_camera.look_at = at
        s.initial_camera.position = pos
        s.initial_camera.up = n
        s.scene.add_point_cloud("/object", self.cloud.astype(np.float32), (150, 150, 150), point_size=0.002)
        self._draw_planes()
        self._draw_hand()
        self._md = s.gui.add_markdown(self._markdown())
        with s.gui.add_folder("x (the plan's decision vector)"):
            self._sliders = []
            for (label, lo, hi, step), v in zip(SLIDERS, self.x_display().values(), strict=True):
                sl = s.gui.add_slider(label, lo, hi, step, float(np.clip(v, lo, hi)))
                sl.on_update(lambda _e: self._on_slider())
                self._sliders.append(sl)
            reset = s.gui.add_button("back to the plan")
            reset.on_click(lambda _e: self._reset())
        if self.scene is not None or self._scene_factory is not None:
            with s.gui.add_folder("simulation (C MuJoCo)"):
                run = s.gui.add_button("simulate the current x")
                run.on_click(lambda _e: self.simulate())
                self._time = s.gui.add_slider("time (s)", 0.0, 1.0, 0.01, 0.0, disabled=True)
                self._time.on_update(lambda _e: self._show_time())
                self.sim_status = s.gui.add_markdown("not run yet")
                """The panel's status line (a viser markdown handle): what :meth:`simulate` did last."""

    def _markdown(self) -> str:
        m = self.metrics

        def num(k: str, fmt: str) -> str:  # a plan JSON without the model's scores (a hand-made plan) shows "–"
            return "–" if m.get(k) is None else format(float(m[k]), fmt)

        verdict = "**GRASP FOUND**" if m["grasp_found"] else f"**NO GRASP FOUND** ({m['no_grasp_reason'] or 'not scored'})"
        kinds = ", ".join(m.get("contact_kinds") or []) or "none"
        return (f"{verdict}\n\nfitness {num('fitness', '.4f')} · GII {num('gii', '.5f')} · A_scoop/A_tot "
                f"{num('area_ratio', '.3f')} · feasible {m['feasible']}\n\ncontacts: {kinds}")

    def _draw_planes(self) -> None:
        from scoopjax import viz

        c = self.cloud.mean(0)
        n = self.normal / np.linalg.norm(self.normal)
        off = float((self.cloud @ n).min()) if self.plane_offset is None else float(self.plane_offset)
        planes = [(np.r_[n, off], (160, 120, 80), "/plane")]
        if self.obstacles is not None:
            planes += [(row, (120, 120, 120), f"/obstacle_{i}") for i, row in enumerate(self.obstacles)]
        for row, color, name in planes:
            q = viz.obstacle_quads(row[None], c, 0.15)[0]
            self.server.scene.add_mesh_simple(name, q.astype(np.float32), np.array([[0, 1, 2], [0, 2, 3]]), color=color,
                                              opacity=0.3, side="double")

    def _draw_hand(self) -> None:
        if self.server is None:
            return
        from scoopjax import viz

        g = viz.hand_geometry_world(self.geometry)
        s = self.server.scene
        s.add_mesh_simple("/hand/scoop", g["scoop"].astype(np.float32), np.array([[0, 1, 2], [0, 2, 3]]),
                          color=(40, 110, 200), opacity=0.6, side="double")
        box = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1], [2, 3, 7], [2, 7, 6],
                        [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
        s.add_mesh_simple("/hand/palm", g["palm"].astype(np.float32), box, color=(240, 150, 50), opacity=0.4, side="double")
        for f, color, name in zip(g["fingers"], ((220, 40, 40), (40, 170, 60)), ("right", "left"), strict=True):
            seg = np.stack([f[:-1], f[1:]], axis=1).astype(np.float32)
            s.add_line_segments(f"/hand/finger_{name}", seg, color, thickness=0.004)
        cp = self.geometry.contact_points.reshape(-1, 3)
        s.add_point_cloud("/contacts", cp.astype(np.float32) if len(cp) else np.zeros((0, 3), np.float32), (0, 0, 0),
                          point_size=0.008, point_shape="circle")

    def _on_slider(self) -> None:
        x = np.array([sl.value for sl in self._sliders], np.float64) * _TO_SI
        with self._lock:
            self._md.content = "evaluating (the first time compiles the model, ~15 s)…"
            self.evaluate(x)
            self._md.content = self._markdown()

    def _reset(self) -> None:
        x = np.asarray(self.plan["x"], np.float64)
        for sl, v in zip(self._sliders, x / _TO_SI, strict=True):
            sl.value = float(v)
        self._on_slider()

    def simulate(self) -> None:
        """Execute the current x in C MuJoCo (the panel's button) and show the outcome in :attr:`sim_status`.

        The scene is built on the first call (:meth:`_ensure_scene`); ``result`` then holds the
        ``SimResult`` and the time slider plays it back.

        Example:
          >>> v = Viewer(np.zeros((4, 3)), example_plan(), start_server=False)
          >>> callable(v.simulate)  # needs the page and a scene: see tests/test_viewer.py
          True
        """
        from scoopjax import sim
        from scoopjax.model.results import X_BOUNDS

        plan = dict(self.plan, x=self.x.tolist(), T_world_hand=self.geometry.T_world_hand.tolist())
        lo = np.array([b[0] for b in X_BOUNDS])
        hi = np.array([b[1] for b in X_BOUNDS])
        if not ((self.x >= lo - 1e-6) & (self.x <= hi + 1e-6)).all():
            self.sim_status.content = "x is outside the simulator's bounds"
            return
        if not self._ensure_scene():
            return
        self.sim_status.content = "simulating…"
        from scoopjax.sim import mesh as mesh_lib

        try:
            self.result = sim.simulate(mesh_lib.transform_plan(plan, self.T_sim), self.scene)
        except ValueError as e:
            self.sim_status.content = f"the simulator rejected the plan: {e}"
            return
        r = self.result
        self.sim_status.content = f"**{'SUCCESS' if r.success else 'FAILURE'}** {r.reason} (lift {r.lift * 1e3:.0f} mm)"
        self._time.max = float(r.times[-1])
        self._time.disabled = False
        self._time.value = 0.0
        self._show_time()

    def _ensure_scene(self) -> bool:
        """Build the scene on the first click (a mesh's CoACD decomposition); False (the panel says
        why) when it cannot be built."""
        if self.scene is not None:
            return True
        self.sim_status.content = "decomposing the mesh into convex parts (CoACD; cached after the first time)…"
        try:
            self.scene, T = self._scene_factory()
        except ValueError as e:
            self.sim_status.content = f"cannot simulate this object: {e}"
            return False
        self.T_sim = np.asarray(T, np.float64)
        return True

    def playback(self, i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The hand frame and the object cloud at sample ``i`` of the last simulation, in the plan's frame.

        Args:
          i: index into the result's ``times``.

        Returns:
          ``(position (3,), wxyz (4,), cloud (M, 3))`` (m): the hand frame's pose and the cloud
          carried by the object's motion since the start, moved back from the simulator's frame
          by ``T_sim``'s inverse.

        Example:
          >>> v = Viewer(np.zeros((4, 3)), example_plan(), start_server=False)
          >>> callable(v.playback)  # needs a simulation: see tests/test_viewer.py
          True
        """
        from scoopjax.spatial import quat_matrix, quat_wxyz

        def rot(q):  # the object's and hand's quaternions from the simulator, normalised first
            return quat_matrix(np.asarray(q, np.float64) / np.linalg.norm(q))

        r = self.result
        R, t = self.T_sim[:3, :3], self.T_sim[:3, 3]
        hp = np.asarray(r.hand_trajectory[i], np.float64)
        pos = R.T @ (hp[:3] - t)
        wxyz = quat_wxyz(R.T @ rot(hp[3:]))
        op, oq = np.asarray(r.object_trajectory[i], np.float64), np.asarray(r.object_trajectory[0], np.float64)
        R_t, R_0 = rot(op[3:]), rot(oq[3:])
        cloud_sim = self.cloud @ R.T + t
        pts = (cloud_sim - oq[:3]) @ R_0 @ R_t.T + op[:3]  # the cloud carried by the object's motion
        return pos, wxyz, (pts - t) @ R

    def _show_time(self) -> None:
        r = self.result
        if r is None:
            return
        i = int(np.searchsorted(r.times, self._time.value).clip(0, len(r.times) - 1))
        pos, wxyz, pts = self.playback(i)
        self.server.scene.add_frame("/playback/hand", axes_length=0.05, axes_radius=0.002, position=pos, wxyz=wxyz)
        self.server.scene.add_point_cloud("/playback/object", pts.astype(np.float32), (90, 90, 200), point_size=0.002)

    def serve_forever(self) -> None:
        """Block until Ctrl-C (the server runs in its own threads).

        Example:
          >>> v = Viewer(np.zeros((40, 3)), example_plan(), start_server=False)
          >>> callable(v.serve_forever)  # blocks: run from the command line (``scoopjax view``)
          True
        """
        try:
            while True:
                time.sleep(1.0)
        except KeyboardInterrupt:
            pass


def main(args: Any) -> int:
    """Serve the viewer for the parsed ``scoopjax view`` arguments until Ctrl-C.

    Args:
      args: ``plan`` (JSON path), ``cloud`` (file, default the plan's ``source_file``), ``scale``
        (default the plan's), ``port``, ``host`` (default 127.0.0.1; see ``scoopjax.cli``).

    Returns:
      0.

    Raises:
      ValueError: viser missing (with the install line), an unreadable plan or cloud.

    Example:
      >>> import argparse
      >>> main(argparse.Namespace(plan="missing.json", cloud=None, scale=None, port=8080, host="127.0.0.1"))
      Traceback (most recent call last):
      ...
      ValueError: missing.json: cannot read the plan
    """
    import json
    from pathlib import Path

    from scoopjax import io

    p = Path(args.plan)
    if p.is_file():
        io.check_input_size(p, "plan")  # from its size, before it is read
    try:
        d = json.loads(p.read_text())
    except OSError:
        raise ValueError(f"{p}: cannot read the plan") from None
    except (json.JSONDecodeError, UnicodeDecodeError):
        raise ValueError(f"{p}: not a plan JSON (write one with 'scoopjax plan FILE --json {p.name}')") from None
    if isinstance(d, list) or "x" not in d:
        raise ValueError(f"{p}: not a single plan (write one with 'scoopjax plan FILE --json {p.name}')")
    src = args.cloud or d.get("source_file")
    if not src:
        raise ValueError(f"{p}: the plan does not name its cloud; give --cloud FILE")
    scale = args.scale if args.scale is not None else float(d.get("scale", 1.0))
    cloud = io.load_points(src, scale=scale)  # size, face count and finiteness checked here, before CoACD
    scene = None
    if Path(src).suffix.lower() in io.MESH_SUFFIXES and io.header_face_count(src) != 0:  # a mesh, not a PLY cloud
        def scene():  # on the first click of the simulation panel (CoACD can take minutes)
            from scoopjax.sim import mesh as mesh_lib

            return mesh_lib.scene_from_mesh(mesh_lib.load_mesh(src, scale=scale), plane_normal=d["plane_normal"],
                                            name=Path(src).stem, budget_s=mesh_lib.COACD_BUDGET_S,
                                            progress=lambda line: print(line, file=sys.stderr, flush=True),
                                            label=Path(src).name)  # the CLI's budget: past it, the convex hull
    host = getattr(args, "host", None) or DEFAULT_HOST
    v = Viewer(cloud, d, scene=scene, port=args.port, host=host)
    port = v.server.get_port()
    warning = exposure_warning(host, port)
    if warning:
        print(warning, file=sys.stderr, flush=True)
    shown = "localhost" if is_loopback(host) else ("THIS_MACHINE" if host in ("0.0.0.0", "::") else host)
    print(f"scoopjax view: open http://{shown}:{port} (Ctrl-C to stop)", flush=True)
    v.serve_forever()
    return 0
