"""Pictures (host-side, matplotlib): the plan in 3D and the GA's convergence.

Lengths are drawn in millimetres (labelled); nothing here is traced.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from scoopjax import hand as hand_lib
from scoopjax.hand import HandParams


def _mpl():
    # The backend is the caller's choice (inline in notebooks; matplotlib falls back to Agg
    # without a display), so it is never switched here.
    import matplotlib.pyplot as plt

    return plt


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
    f_h = np.asarray(hand_lib.finger_points_h(x[:2], q, x[4], hand), np.float64)
    R_hu = np.asarray(hand_lib.R_hand_upper(x[4]), np.float64)
    lo, hi = (np.asarray(v, np.float64) for v in hand_lib.palm_box_u(hand))
    corners_u = np.array([[a, b, c] for a in (lo[0], hi[0]) for b in (lo[1], hi[1]) for c in (lo[2], hi[2])])
    to_w = lambda p: p @ T[:3, :3].T + T[:3, 3]
    return {
        "scoop": to_w(np.asarray(hand_lib.scoop_corners_h(hand), np.float64)),
        "palm": to_w(corners_u @ R_hu.T),
        "fingers": to_w(f_h),
    }


def plot_plan(cloud: Any, plan: Any, *, hand: HandParams | None = None, ax=None, title: str | None = None):
    """3D figure of the object, the hand at the pre-grasp pose, the contacts and the sliding plane.

    Args:
      cloud: (M, 3) object points in the world (m).
      plan: a :class:`scoopjax.Plan` (single, not batched).
      hand: the hand used to plan (default ``HandParams()``).
      ax: optional matplotlib 3D axes to draw into.
      title: optional title (default: the plan's variables in degrees and mm).

    Returns:
      The matplotlib ``Figure`` (lengths drawn in mm).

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
    ax.scatter(*(pts * mm).T, s=2, c="tab:gray", alpha=0.5, label="object")
    ax.add_collection3d(Poly3DCollection([geo["scoop"] * mm], facecolor="tab:blue", alpha=0.35, edgecolor="k"))
    palm = geo["palm"] * mm
    faces = [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]]
    ax.add_collection3d(Poly3DCollection([palm[f] for f in faces], facecolor="tab:orange", alpha=0.25, edgecolor="k"))
    for f, color in zip(geo["fingers"], ("tab:red", "tab:green")):
        ax.plot(*(f * mm).T, "-o", color=color, lw=4, ms=3)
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


def save(fig, path: str) -> None:
    """Write ``fig`` to ``path`` atomically (temporary file, then rename).

    Args:
      fig: a matplotlib ``Figure``.
      path: the image file; its suffix picks the format (``.png`` when it has none); missing
        folders are created.

    Example:
      >>> import matplotlib; matplotlib.use("Agg")  # no display needed
      >>> import os, tempfile, matplotlib.pyplot as plt
      >>> fig, _ = plt.subplots()
      >>> tmp = tempfile.TemporaryDirectory()
      >>> save(fig, os.path.join(tmp.name, "figs", "empty.png"))
      >>> os.listdir(os.path.join(tmp.name, "figs"))  # no temporary file left
      ['empty.png']
      >>> plt.close(fig); tmp.cleanup()
    """
    import os
    import tempfile

    d = os.path.dirname(os.path.abspath(path))
    os.makedirs(d, exist_ok=True)
    ext = os.path.splitext(path)[1] or ".png"
    fd, tmp = tempfile.mkstemp(dir=d, suffix=ext)
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=120, bbox_inches="tight")
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
