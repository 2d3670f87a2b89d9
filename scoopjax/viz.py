"""Pictures (host-side, matplotlib): the plan in 3D, its footprint on the scoop, the GA's convergence.

Lengths are drawn in millimetres (labelled); nothing here is traced. A plan whose model found no
grasp (``Plan.grasp_found`` False) is drawn under a red "NO GRASP FOUND" banner.
"""

from __future__ import annotations

from typing import Any

import jax
import numpy as np

from scoopjax.model import hand as hand_lib
from scoopjax.model.hand import HandParams


def _mpl():
    # The backend is the caller's choice (inline in notebooks; matplotlib falls back to Agg
    # without a display), so it is never switched here.
    import matplotlib.pyplot as plt

    return plt


@jax.jit
def _hand_points(x, q, hand):
    """The model's hand geometry at (x, q) in one compiled program (a host call otherwise
    dispatches one program per operation): finger points in H, R_HU, the palm box in U, the
    scoop corners in H."""
    return (hand_lib.finger_points_h(x[:2], q, x[4], hand), hand_lib.R_hand_upper(x[4]), hand_lib.palm_box_u(hand),
            hand_lib.scoop_corners_h(hand))


def hand_geometry_world(plan: Any, hand: HandParams | None = None) -> dict[str, np.ndarray]:
    """World-frame geometry of the hand at the plan's pre-grasp pose with its closed fingers.

    Args:
      plan: a single :class:`scoopjax.Plan`, or any object with its fields ``x`` (5,) (rad, m),
        ``q`` (2, n) (rad) and ``T_world_hand`` (4, 4) (m).
      hand: the hand used to plan (default ``HandParams()``).

    Returns:
      dict with ``scoop`` (4, 3) corners, ``palm`` (8, 3) box corners and ``fingers``
      (2, n + 1, 3) joint/tip positions, all in the world frame, in metres (float64).

    Example:
      >>> import numpy as np
      >>> from types import SimpleNamespace
      >>> T = np.eye(4); T[:3, 3] = [0.4, 0.0, 0.7]  # hand frame H 0.4 m ahead, on a 0.7 m table
      >>> geo = hand_geometry_world(SimpleNamespace(x=np.zeros(5), q=np.zeros((2, 4)), T_world_hand=T))
      >>> {k: v.shape for k, v in geo.items()}
      {'scoop': (4, 3), 'palm': (8, 3), 'fingers': (2, 5, 3)}
      >>> geo["scoop"][1].round(3).tolist()  # the right corner of the scoop tip, 160 mm ahead
      [0.56, -0.055, 0.7]
    """
    hand = HandParams() if hand is None else hand
    x = np.asarray(plan.x, np.float32)
    T = np.asarray(plan.T_world_hand, np.float64)
    q = np.asarray(plan.q, np.float32)
    f_h, R_hu, (lo, hi), scoop_h = jax.tree_util.tree_map(lambda v: np.asarray(v, np.float64), _hand_points(x, q, hand))
    corners_u = np.array([[a, b, c] for a in (lo[0], hi[0]) for b in (lo[1], hi[1]) for c in (lo[2], hi[2])])
    to_w = lambda p: p @ T[:3, :3].T + T[:3, 3]
    return {
        "scoop": to_w(scoop_h),
        "palm": to_w(corners_u @ R_hu.T),
        "fingers": to_w(f_h),
    }


def _no_grasp(plan: Any) -> str | None:
    """The banner text for a plan the model found no grasp in, else None (plain objects: None)."""
    found = getattr(plan, "grasp_found", None)
    if found is None or bool(np.asarray(found)):
        return None
    return f"NO GRASP FOUND ({getattr(plan, 'no_grasp_reason', '') or 'no finger contact'}): do not execute"


def obstacle_quads(obstacles: Any, center: np.ndarray, span: float) -> list[np.ndarray]:
    """Square patches of obstacle planes for drawing, centred on a point's projection.

    Args:
      obstacles: (K, 4) rows [n, c] of the planes n̂·p = c, n̂ = n/|n| (world frame, m; c is the
        offset along the unit normal, as the CLI's ``--obstacle`` rows are written).
      center: (3,) world point (m); each patch is centred on its projection onto the plane.
      span: half the side of each square (m).

    Returns:
      K arrays (4, 3) of corner points in the world (m), in order around the square.

    Example:
      >>> q = obstacle_quads([[0.0, 0.0, 2.0, 0.1]], np.array([0.3, 0.0, 0.5]), 0.1)[0]  # the plane z = 0.1
      >>> q.shape, bool(np.allclose(q[:, 2], 0.1)), q.mean(0).round(3).tolist()
      ((4, 3), True, [0.3, 0.0, 0.1])
    """
    quads = []
    for row in np.atleast_2d(np.asarray(obstacles, np.float64)):
        n = row[:3] / np.linalg.norm(row[:3])
        o = center - (center @ n - row[3]) * n
        a = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
        a /= np.linalg.norm(a)
        b = np.cross(n, a)
        quads.append(np.array([o + span * (sa * a + sb * b) for sa, sb in ((-1, -1), (1, -1), (1, 1), (-1, 1))]))
    return quads


def plot_plan(cloud: Any, plan: Any, *, hand: HandParams | None = None, ax=None, title: str | None = None,
              obstacles: Any = None, legend: bool = True):
    """3D figure of the object, the hand at the pre-grasp pose, the contacts and the sliding plane.

    Args:
      cloud: (M, 3) object points in the world (m).
      plan: a :class:`scoopjax.Plan` (single, not batched).
      hand: the hand used to plan (default ``HandParams()``).
      ax: optional matplotlib 3D axes to draw into.
      title: optional title (default: the plan's variables in degrees and mm).
      obstacles: optional (K, 4) obstacle planes [n, c] in the world (free side n·p ≥ c), drawn
        as grey patches.
      legend: draw the legend (object, scoop, palm, fingers, contacts, planes).

    Returns:
      The matplotlib ``Figure`` (lengths drawn in mm); a plan with ``grasp_found`` False gets a
      red "NO GRASP FOUND" banner.

    Example:
      >>> import matplotlib; matplotlib.use("Agg")  # no display needed
      >>> import matplotlib.pyplot as plt, numpy as np
      >>> from types import SimpleNamespace
      >>> T = np.eye(4); T[:3, 3] = [0.4, 0.0, 0.7]
      >>> plan = SimpleNamespace(  # the fields of a scoopjax.Plan that are drawn
      ...     x=np.zeros(5), q=np.zeros((2, 4)), T_world_hand=T, plane_normal=np.array([0.0, 0.0, 1.0]),
      ...     contact_points=np.zeros((10, 3)), contact_mask=np.zeros(10, bool),
      ...     fitness=0.0, gii=0.0, area_ratio=0.0)
      >>> fig = plot_plan(np.full((16, 3), [0.5, 0.0, 0.72]), plan, title="straight fingers")
      >>> fig.axes[0].get_title(), fig.axes[0].get_zlabel()
      ('straight fingers', 'z (mm)')
      >>> plt.close(fig)
    """
    plt = _mpl()
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    if ax is None:
        fig = plt.figure(figsize=(7, 6))
        ax = fig.add_subplot(111, projection="3d")
    else:
        fig = ax.figure
    mm = 1e3
    pts = np.asarray(cloud, np.float64)
    geo = hand_geometry_world(plan, hand)
    from matplotlib.patches import Patch

    ax.scatter(*(pts * mm).T, s=2, c="tab:gray", alpha=0.5, label="object")
    ax.add_collection3d(Poly3DCollection([geo["scoop"] * mm], facecolor="tab:blue", alpha=0.35, edgecolor="k"))
    palm = geo["palm"] * mm
    faces = [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]]
    ax.add_collection3d(Poly3DCollection([palm[f] for f in faces], facecolor="tab:orange", alpha=0.25, edgecolor="k"))
    for f, color, lab in zip(geo["fingers"], ("tab:red", "tab:green"), ("right finger", "left finger"), strict=True):
        ax.plot(*(f * mm).T, "-o", color=color, lw=4, ms=3, label=lab)
    cm = np.asarray(plan.contact_mask, bool)
    c = np.asarray(plan.contact_points, np.float64)[cm] * mm
    if len(c):
        ax.scatter(*c.T, s=60, c="k", marker="*", label="contacts")
    # Sliding plane patch around the object.
    n = np.asarray(plan.plane_normal, np.float64)
    T = np.asarray(plan.T_world_hand, np.float64)
    ex, ey = T[:3, 0], T[:3, 1]
    o = T[:3, 3] - 0.003 * n
    span = 0.12
    quad = np.array([o + a * ex * span * 2 + b * ey * span for a, b in ((-0.3, -1), (1.2, -1), (1.2, 1), (-0.3, 1))])
    ax.add_collection3d(Poly3DCollection([quad * mm], facecolor="tab:brown", alpha=0.12))
    handles = [Patch(facecolor="tab:blue", alpha=0.35, label="scoop"), Patch(facecolor="tab:orange", alpha=0.25, label="palm"),
               Patch(facecolor="tab:brown", alpha=0.2, label="sliding plane")]
    if obstacles is not None and len(np.atleast_2d(obstacles)):
        for q in obstacle_quads(obstacles, pts.mean(0), 0.08):
            ax.add_collection3d(Poly3DCollection([q * mm], facecolor="tab:gray", alpha=0.15, edgecolor="tab:gray"))
        handles.append(Patch(facecolor="tab:gray", alpha=0.3, label="obstacle plane"))
    if legend:
        h0, _ = ax.get_legend_handles_labels()
        ax.legend(handles=h0 + handles, loc="upper left", fontsize=7, framealpha=0.7)
    banner = _no_grasp(plan)
    if banner:
        fig.text(0.5, 0.98, banner, ha="center", va="top", color="white", fontsize=11, weight="bold",
                 bbox=dict(facecolor="tab:red", edgecolor="none", pad=4))
    allp = np.concatenate([pts * mm, palm, geo["fingers"].reshape(-1, 3) * mm, geo["scoop"] * mm])
    mid, half = allp.mean(0), (allp.max(0) - allp.min(0)).max() / 2
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")
    if title is None:
        x = np.asarray(plan.x, np.float64)
        title = (
            f"θR={np.degrees(x[0]):.0f}°  θL={np.degrees(x[1]):.0f}°  d={x[2] * 1e3:.1f} mm  "
            f"γ={np.degrees(x[3]):.0f}°  α={np.degrees(x[4]):.0f}°\n"
            f"fitness={float(plan.fitness):.3f}  GII={float(plan.gii):.4f}  A/Atot={float(plan.area_ratio):.2f}"
        )
    ax.set_title(title, fontsize=9)
    return fig


def plot_footprint(cloud: Any, plan: Any, *, hand: HandParams | None = None, ax=None):
    """Top view of the object on the scoop, in the hand frame H, with d and γ marked.

    The object's points (projected on the scoop plane), the scoop outline, its centre, the
    object centre's projection at x = scoop centre + d, and the reference axis of γ = 0 (P's x,
    seen from H) with the angle γ from it to H's x.

    Args:
      cloud: (M, 3) object points in the world (m).
      plan: a single :class:`scoopjax.Plan` (``x``, ``T_world_hand``; ``object_center`` used when
        present, else the cloud's centroid).
      hand: the hand used to plan (default ``HandParams()``).
      ax: optional matplotlib axes.

    Returns:
      The matplotlib ``Figure`` (mm, H's x to the right).

    Example:
      >>> import matplotlib; matplotlib.use("Agg")
      >>> import matplotlib.pyplot as plt, numpy as np
      >>> from types import SimpleNamespace
      >>> T = np.eye(4); T[0, 3] = -0.1  # H 100 mm behind the object: d = 20 mm
      >>> fig = plot_footprint(np.zeros((8, 3)), SimpleNamespace(x=np.array([0, 0, 0.02, 0.0, 0.0]), T_world_hand=T))
      >>> fig.axes[0].get_xlabel(), any("d = 20.0 mm" in t.get_text() for t in fig.axes[0].texts)
      ('x of H (mm)', True)
      >>> plt.close(fig)
    """
    plt = _mpl()
    hand = HandParams() if hand is None else hand
    if ax is None:
        fig, ax = plt.subplots(figsize=(5, 4))
    else:
        fig = ax.figure
    mm = 1e3
    T = np.asarray(plan.T_world_hand, np.float64)
    x = np.asarray(plan.x, np.float64)
    pts = np.asarray(cloud, np.float64)
    to_h = lambda p: (np.atleast_2d(p) - T[:3, 3]) @ T[:3, :3]
    ph = to_h(pts) * mm
    c_w = np.asarray(getattr(plan, "object_center", pts.mean(0)), np.float64)
    ch = to_h(c_w)[0] * mm
    L, w = hand.scoop_length * mm, hand.scoop_half_width * mm
    ax.add_patch(plt.Rectangle((0, -w), L, 2 * w, facecolor="tab:blue", alpha=0.2, edgecolor="tab:blue", label="scoop"))
    ax.scatter(ph[:, 0], ph[:, 1], s=2, c="tab:gray", alpha=0.5, label="object (top view)")
    sc_x = float(hand.scoop_center_x) * mm
    ax.plot([sc_x], [0], "+", color="tab:blue", ms=12, mew=2, label="scoop centre")
    ax.plot([ch[0]], [ch[1]], "x", color="k", ms=8, mew=2, label="object centre")
    ax.annotate("", xy=(sc_x + x[2] * mm, -w * 0.6), xytext=(sc_x, -w * 0.6),
                arrowprops=dict(arrowstyle="<->", color="tab:purple"))
    ax.text(sc_x + x[2] * mm / 2, -w * 0.6 - 6, f"d = {x[2] * mm:.1f} mm", ha="center", va="top", color="tab:purple", fontsize=8)
    g = x[3]
    r = 0.35 * L
    ref = np.array([np.cos(-g), np.sin(-g)])  # P's x axis seen from H: H's x rotated by −γ
    ax.annotate("", xy=(ch[0] + r * ref[0], ch[1] + r * ref[1]), xytext=(ch[0], ch[1]),
                arrowprops=dict(arrowstyle="->", color="tab:green"))
    ax.annotate("", xy=(ch[0] + r, ch[1]), xytext=(ch[0], ch[1]), arrowprops=dict(arrowstyle="->", color="k"))
    ax.text(ch[0] + r * ref[0], ch[1] + r * ref[1], f"  γ = 0 axis (γ = {np.degrees(g):.0f}°)", color="tab:green", fontsize=8)
    ax.text(ch[0] + r, ch[1], "  H's x", fontsize=8, va="center")
    ax.set_aspect("equal")
    ax.set_xlabel("x of H (mm)")
    ax.set_ylabel("y of H (mm)")
    ax.set_title("footprint on the scoop (top view)", fontsize=9)
    ax.legend(fontsize=7, loc="upper right", framealpha=0.7)
    ax.grid(alpha=0.3)
    return fig


def plot_report(cloud: Any, plan: Any, *, hand: HandParams | None = None, obstacles: Any = None):
    """The picture the command line writes: the 3D plan (with legend) beside its footprint top view.

    Args:
      cloud: (M, 3) object points in the world (m).
      plan: a single :class:`scoopjax.Plan`.
      hand: the hand used to plan (default ``HandParams()``).
      obstacles: optional (K, 4) obstacle planes [n, c] in the world.

    Returns:
      The matplotlib ``Figure`` (two panels; the "NO GRASP FOUND" banner when the model found none).

    Example:
      >>> import matplotlib; matplotlib.use("Agg")
      >>> import matplotlib.pyplot as plt, numpy as np
      >>> from types import SimpleNamespace
      >>> T = np.eye(4); T[0, 3] = -0.1
      >>> plan = SimpleNamespace(x=np.zeros(5), q=np.zeros((2, 4)), T_world_hand=T, plane_normal=np.array([0.0, 0, 1]),
      ...                        contact_points=np.zeros((10, 3)), contact_mask=np.zeros(10, bool), fitness=0.0, gii=0.0,
      ...                        area_ratio=0.0, grasp_found=False, no_grasp_reason="no finger contact")
      >>> fig = plot_report(np.full((16, 3), [0.0, 0.0, 0.02]), plan, obstacles=[[1.0, 0, 0, 0.1]])
      >>> len(fig.axes), [t.get_text() for t in fig.texts]
      (2, ['NO GRASP FOUND (no finger contact): do not execute'])
      >>> plt.close(fig)
    """
    plt = _mpl()
    fig = plt.figure(figsize=(12, 5.5))
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    plot_plan(cloud, plan, hand=hand, ax=ax3, obstacles=obstacles)
    plot_footprint(cloud, plan, hand=hand, ax=fig.add_subplot(1, 2, 2))
    fig.subplots_adjust(wspace=0.35)
    return fig


def plot_convergence(plans: Any, *, ax=None, labels: list[str] | None = None):
    """Best fitness per generation for one plan or a batch (leading axis), as a line plot.

    Args:
      plans: a :class:`scoopjax.Plan` (or a batch from ``plan_batch``), or any object with its
        ``history`` field: (G + 1,) or (B, G + 1) best fitness per generation, NaN where unused.
      ax: optional matplotlib axes to draw into.
      labels: optional one legend label per plan.

    Returns:
      The matplotlib ``Figure``: one line per plan, NaN generations left out.

    Example:
      >>> import matplotlib; matplotlib.use("Agg")  # no display needed
      >>> import matplotlib.pyplot as plt, numpy as np
      >>> from types import SimpleNamespace
      >>> fig = plot_convergence(SimpleNamespace(history=np.array([0.1, 0.25, 0.3, np.nan])))
      >>> fig.axes[0].lines[0].get_ydata().tolist()  # the stopped generation is not drawn
      [0.1, 0.25, 0.3]
      >>> plt.close(fig)
    """
    plt = _mpl()
    if ax is None:
        fig, ax = plt.subplots(figsize=(5, 3.5))
    else:
        fig = ax.figure
    h = np.atleast_2d(np.asarray(plans.history, np.float64))
    for i, row in enumerate(h):
        ok = np.isfinite(row)
        ax.plot(np.flatnonzero(ok), row[ok], "-o", ms=3, label=None if labels is None else labels[i])
    ax.set_xlabel("generation (0 = initial population)")
    ax.set_ylabel("best fitness so far")
    ax.grid(alpha=0.3)
    if labels is not None:
        ax.legend(fontsize=8)
    return fig


_PLANE_COLOURS = {"table": (0.2, 0.6, 1.0), "floor": (0.55, 0.45, 0.3), "wall": (0.6, 0.3, 0.9),
                  "box_floor": (0.1, 0.8, 0.7), "box_wall": (0.9, 0.6, 0.1), "object_face": (0.9, 0.9, 0.2),
                  "other": (0.6, 0.6, 0.6)}
"""Overlay colour of each plane kind (RGB in [0, 1])."""


def project(points: np.ndarray, capture: Any) -> np.ndarray:
    """(K, 2) pixel (u, v) of world points in a capture's image (NaN behind the camera).

    Args:
      points: (K, 3) world points (m).
      capture: a ``scoopjax.perception.sensors.Capture`` (intrinsics, camera pose).

    Example:
      >>> from types import SimpleNamespace
      >>> cap = SimpleNamespace(T_world_camera=np.eye(4), intrinsics=SimpleNamespace(fx=100.0, fy=100.0, cx=5.0, cy=5.0))
      >>> project(np.array([[0.01, 0.0, 1.0]]), cap).tolist()
      [[6.0, 5.0]]
    """
    T = np.asarray(capture.T_world_camera, float)
    Pc = (np.asarray(points, float) - T[:3, 3]) @ T[:3, :3]
    K = capture.intrinsics
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = np.c_[K.fx * Pc[:, 0] / Pc[:, 2] + K.cx, K.fy * Pc[:, 1] / Pc[:, 2] + K.cy]
    uv[Pc[:, 2] <= 0] = np.nan
    return uv


def plot_segmentation(seg: Any, capture: Any, *, plan: Any = None, plane: Any = None, hand: HandParams | None = None,
                      ax=None, title: str | None = None):
    """The segmentation drawn on the capture's image: planes coloured by kind, object clusters
    outlined with their ids, the target in red, and the plan's scoop and fingers projected.

    Args:
      seg: a ``Segmentation`` of the capture's pixels (``scoopjax.workflows.pipeline.segment_capture``).
      capture: the ``scoopjax.perception.sensors.Capture`` (RGB if it has one, else the depth).
      plan: optional ``Plan`` to draw (its scoop quad and finger chains, projected).
      plane: optional sliding plane of the plan (named in the title).
      hand: the hand used to plan (default ``HandParams()``).
      ax: optional matplotlib axes.
      title: optional title.

    Returns:
      The matplotlib figure.

    Example:
      >>> import numpy as np
      >>> from scoopjax.workflows import pipeline
      >>> from scoopjax.perception import sensors
      >>> v, u = np.mgrid[:120, :160]
      >>> z = 0.8 / (1 + 0.6 * (v - 59.5) / 200.0)
      >>> z = np.where((abs(u - 80) < 12) & (abs(v - 60) < 12), z - 0.05, z)
      >>> cap = sensors.load_capture(z, sensors.Intrinsics(200.0, 200.0, 79.5, 59.5))
      >>> fig = plot_segmentation(pipeline.segment_capture(cap), cap)
      >>> len(fig.axes)
      1
    """
    plt = _mpl()
    H, W = capture.depth.shape
    if ax is None:
        fig, ax = plt.subplots(figsize=(8, 8 * H / W))
    else:
        fig = ax.figure
    if capture.rgb is not None:
        ax.imshow(capture.rgb)
    else:
        ax.imshow(capture.depth, cmap="gray_r")
    pi = np.asarray(seg.plane_index).reshape(H, W)
    over = np.zeros((H, W, 4))
    handles = []
    for i, pl in enumerate(seg.planes):
        col = _PLANE_COLOURS.get(pl.kind, (0.6, 0.6, 0.6))
        over[pi == i] = (*col, 0.35)
        handles.append(plt.Rectangle((0, 0), 1, 1, color=col, alpha=0.6,
                                     label=f"plane {i}: {pl.kind}" + (" (touched)" if pl.touches else "")))
    ax.imshow(over)
    oi = np.asarray(seg.object_index if seg.object_index is not None else -np.ones(H * W)).reshape(H, W)
    for o in seg.objects:
        m = oi == o.id
        if not m.any():
            continue
        tgt = o.id == seg.target_id
        ax.contour(m.astype(float), levels=[0.5], colors=["red" if tgt else "white"], linewidths=2.0 if tgt else 0.8)
        v, u = np.nonzero(m)
        ax.text(float(np.median(u)), float(np.median(v)), f"{o.id}", color="red" if tgt else "white",
                fontsize=9 if tgt else 7, ha="center", va="center", weight="bold")
    if plan is not None:
        geo = hand_geometry_world(plan, hand)
        sq = project(geo["scoop"][[0, 1, 2, 3, 0]], capture)
        ax.plot(sq[:, 0], sq[:, 1], "-", color="lime", lw=2, label="scoop")
        for f in geo["fingers"]:
            uv = project(f, capture)
            ax.plot(uv[:, 0], uv[:, 1], "-o", color="magenta", lw=1.5, ms=2)
        banner = _no_grasp(plan)
        if banner:
            ax.text(0.5, 0.02, banner, transform=ax.transAxes, color="white", ha="center",
                    bbox=dict(facecolor="red", alpha=0.8))
    ax.set_xlim(-0.5, W - 0.5)
    ax.set_ylim(H - 0.5, -0.5)
    ax.set_axis_off()
    if handles:
        ax.legend(handles=handles, loc="upper right", fontsize=7, framealpha=0.7)
    name = f"target: object {seg.target_id}" + (f", plan on the {plane.kind}" if plane is not None else "")
    ax.set_title(title or name)
    return fig


def save(fig, path: str, *, close: bool = True) -> None:
    """Write ``fig`` to ``path`` atomically (temporary file, then rename), then close it.

    Closing frees the figure (pyplot keeps every open figure alive: a loop that saves one per
    object would grow without bound and warn after 20).

    Args:
      fig: a matplotlib ``Figure``.
      path: the image file; its suffix picks the format (``.png`` when it has none); missing
        folders are created.
      close: close ``fig`` afterwards, also when writing failed (False: keep it open, e.g. to
        show it in a notebook).

    Example:
      >>> import matplotlib; matplotlib.use("Agg")  # no display needed
      >>> import os, tempfile, matplotlib.pyplot as plt
      >>> fig, _ = plt.subplots()
      >>> tmp = tempfile.TemporaryDirectory()
      >>> save(fig, os.path.join(tmp.name, "figs", "empty.png"))
      >>> os.listdir(os.path.join(tmp.name, "figs")), plt.fignum_exists(fig.number)  # no temporary file left; closed
      (['empty.png'], False)
      >>> tmp.cleanup()
    """
    import os

    from scoopjax import io

    ext = os.path.splitext(path)[1] or ".png"
    try:
        with io.atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=120, bbox_inches="tight", format=ext[1:])
    finally:
        if close:
            import matplotlib.pyplot as plt

            plt.close(fig)
