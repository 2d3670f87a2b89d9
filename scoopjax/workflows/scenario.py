"""The one trial type: an object in a scene, the planner's inputs and the simulated scene.

A trial is built from a recipe, :class:`TrialSpec` (object, rest pose, yaw, scene kind and its
arguments, objective, seeds), into a :class:`Scenario`: a partial, noisy view cloud of the object
(``synthetic.sample_cloud``), the sliding plane, the γ reference axis, the obstacle planes and
the bounds of x, with the matching ``sim.SimScene`` it is executed in. The scene kinds are the
paper's experiments (:data:`SETUPS`): the open table (Exp. 1), the wall with either slide
(Exp. 2), the cracker box's face and the open box (Exp. 3). What happens to a set of trials
(planning, the physics, the start-pose perturbation and the success rule) is
:mod:`scoopjax.workflows.trials`; their summaries by success rule are
:mod:`scoopjax.workflows.outcomes`.

Not to be confused with ``scoopjax.planning.robust.Scenarios``: the robust objective's set of
perturbations of *one* problem (cloud noise, pose jitter) that the planner averages over. A
:class:`Scenario` here is one whole trial of an experiment.

Units: SI inside (m, rad); records carry degrees and millimetres in fields whose names say so.

Example:
  >>> sorted(SETUPS)
  ['box', 'object', 'table', 'wall']
"""

from __future__ import annotations

import dataclasses
import math

import jax
import numpy as np

from scoopjax.data import objects
from scoopjax.data import synthetic as scene
from scoopjax.model.hand import HandParams
from scoopjax.model.results import Bounds
from scoopjax.sim import SimScene

VIEW_POINTS = 1024
"""Points drawn from the camera's view of the object (before the planner's resampling)."""
D_MAX = 0.08
"""The default upper bound of d (m): ``Bounds.default()``'s and the simulator's plan validation's."""
GAMMA_CONSTRAINED = (-math.radians(30.0), math.radians(30.0))
"""γ range when the slide must head into a second constraint (wall, box wall)."""
TABLE_BOX = (np.array([0.0, 0.0, -0.02]), np.array([0.6, 0.45, 0.02]))
"""The table as a static box (centre, half extents, m; when the sliding plane is not the table)."""
BOX_CLEARANCE = 0.087
"""Inner length (m) of the Exp. 3 box along the slide beyond the object and the scoop: start gap
15 + palm 20 + the palm's corners at γ = 30° 30 + 22 mm spare (the 0.40 m box of ``synthetic`` is
a 153 mm object + a 160 mm scoop + this)."""


@dataclasses.dataclass(frozen=True, eq=False)
class Scenario:
    """One trial: the planner's inputs and the simulated scene (SI, world frame).

    ``lower``/``upper`` are the bounds of x for the hand the scenario was built for (d's lower
    bound from :func:`d_bounds`). Planning other designs replaces d's lower bound per design
    (:func:`scenario_bounds`): where a constraint lies ahead of the object (``tip_room`` not
    None) it keeps the design's scoop tip from passing it.

    Raises:
      ValueError: an array of the wrong shape.

    Example:
      >>> s = Scenario(np.zeros((8, 3)), [0, 0, 1], 0.0, [1, 0, 0], np.zeros((0, 4)),
      ...              [-3.1, 0.0, 0.0, -3.1, -0.3], [0.0, 3.1, 0.08, 3.1, 0.3], SimScene.box(), label="box")
      >>> s.plane_normal.tolist(), s.tip_room
      ([0.0, 0.0, 1.0], None)
    """

    cloud: np.ndarray
    """(M, 3) view cloud of the object (world, m)."""
    plane_normal: np.ndarray
    """(3,) sliding-plane normal (world), toward the object."""
    plane_offset: float
    """Plane offset along the normal (m): the plane is ``n · p = offset``."""
    reference_axis: np.ndarray
    """(3,) world axis from which γ is measured."""
    obstacles: np.ndarray
    """(K, 4) obstacle planes [n, c] (world, free where n · p ≥ c, m); K may be 0."""
    lower: np.ndarray
    """(5,) lower bounds of x (rad, rad, m, rad, rad)."""
    upper: np.ndarray
    """(5,) upper bounds of x; d's is the upper bound for every design."""
    sim_scene: object
    """The ``sim.SimScene`` the plan is executed in."""
    tip_room: float | None = None
    """Room (m) from the cloud's centroid to the constraint ahead of it along the approach (the
    wall, the table under a wall slide, a box wall); None on the open table."""
    label: str = ""
    """A name for the records (e.g. ``"table/apple/0"``)."""
    height_m: float | None = None
    """Object height above its support (along world z, m); None where unknown."""
    info: dict = dataclasses.field(default_factory=dict)
    """Fields the trial records carry (the scene kind, d bounds in mm, the box size in mm)."""

    def __post_init__(self) -> None:
        for name, shape in (("cloud", (None, 3)), ("plane_normal", (3,)), ("reference_axis", (3,)),
                            ("obstacles", (None, 4)), ("lower", (5,)), ("upper", (5,))):
            a = np.asarray(getattr(self, name), np.float64)
            if a.ndim != len(shape) or any(n is not None and n != m for n, m in zip(shape, a.shape, strict=True)):
                raise ValueError(f"Scenario.{name} must have shape {shape} (None: any), got {a.shape}")
            object.__setattr__(self, name, a)


def scenario_bounds(scenario: Scenario, hand: HandParams, *, replan: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """The (5,) lower and upper bounds of x for one design in one scenario (SI).

    The object centre projects to ``d_origin_x + d`` on the scoop axis, so the scoop tip lies
    ``scoop_length − d_origin_x − d`` ahead of it; ahead of a constraint ``tip_room`` away, d's
    lower bound is ``scoop_length − d_origin_x − tip_room`` (≥ 0, and at least 10 mm below d's
    upper bound): the rule of the paper's Experiment 2 ("based on the length of the fingers" for
    the re-plan, ``replan=True``: d's lower bound 0).

    Args:
      scenario: the scenario.
      hand: one design (scalar leaves).
      replan: the bounds of the one re-plan (d down to 0).

    Returns:
      ``(lower, upper)``, each (5,) float64 (rad, rad, m, rad, rad).

    Example:
      >>> s = Scenario(np.zeros((8, 3)), [0, 0, 1], 0.0, [1, 0, 0], np.zeros((0, 4)),
      ...              [-3.1, 0.0, 0.0, -3.1, -0.3], [0.0, 3.1, 0.08, 3.1, 0.3], SimScene.box(), tip_room=0.05)
      >>> lo, hi = scenario_bounds(s, HandParams())  # 160 mm scoop, d from its centre: tip 80 mm - d ahead
      >>> round(float(lo[2]), 3), round(float(hi[2]), 3)
      (0.03, 0.08)
      >>> round(float(scenario_bounds(s, HandParams(), replan=True)[0][2]), 3)
      0.0
    """
    lo, hi = scenario.lower.copy(), scenario.upper.copy()
    d_max = float(hi[2])
    if scenario.tip_room is None or replan:
        lo[2] = 0.0
    else:
        reach = float(hand.scoop_length) - float(hand.d_origin_x)
        lo[2] = min(max(0.0, reach - float(scenario.tip_room)), d_max - 0.01)
    return lo, hi


def d_bounds(room: float | None, hand=None, d_max: float | None = None) -> tuple[float, float]:
    """d bounds (m) of a hand: [0, d_max] on the open table; ahead of a constraint, the lower bound
    keeps the scoop tip from passing it.

    The object centre projects to ``d_origin_x + d`` on the scoop axis (``scoop_center_x + d``
    for the default hand), so the tip is ``scoop_length − d_origin_x − d`` beyond it; the tip must
    stop at the constraint ``room`` ahead of the centre along the approach (the paper sets d's
    bounds from the hand's dimensions for Experiment 2). ``hand`` default ``HandParams()``,
    ``d_max`` default :data:`D_MAX`.

    Example:
      >>> [round(v, 3) for v in d_bounds(0.05)], d_bounds(None)
      ([0.03, 0.08], (0.0, 0.08))
    """
    d_max = D_MAX if d_max is None else float(d_max)
    if room is None:
        return (0.0, d_max)
    if hand is None:  # the default hand: scoop_length − d_origin_x = scoop_center_x
        reach = float(HandParams().scoop_center_x)
    else:
        reach = float(hand.scoop_length) - float(hand.d_origin_x)
    lo = min(max(0.0, reach - room), d_max - 0.01)
    return (lo, d_max)


def replan_scenario(sc: Scenario) -> Scenario:
    """The scenario of the one re-plan: d bounded by the fingers, not by where the scoop tip stops.

    The first plan's lower d bound keeps the scoop tip from passing the constraint ahead of the
    object (:func:`d_bounds`); on walls that forces d ≈ 65–80 mm, where the fingers no longer reach
    the object. The paper bounds d by the fingers, so the re-plan lets d go down to 0: the
    closed-loop slide then simply stops where the tip meets the constraint (the measured d stops
    decreasing), and the obstacle planes still keep the fingers out of the constraint.

    Example:
      >>> s = Scenario(np.zeros((8, 3)), [0, 0, 1], 0.0, [1, 0, 0], np.zeros((0, 4)),
      ...              [-3.1, 0.0, 0.05, -3.1, -0.3], [0.0, 3.1, 0.08, 3.1, 0.3], SimScene.box())
      >>> float(replan_scenario(s).lower[2]), float(s.lower[2])
      (0.0, 0.05)
    """
    lo = np.asarray(sc.lower, float).copy()
    lo[2] = 0.0
    return dataclasses.replace(sc, lower=lo)


# ----------------------------------------------------------------------------------------------
# Scene setups (Experiments 1, 2, 3)
# ----------------------------------------------------------------------------------------------


def _rx180() -> np.ndarray:
    T = np.eye(4)
    T[1, 1] = T[2, 2] = -1.0
    return T


def pose_matrix(name: str, pose: str) -> np.ndarray:
    """A rest pose by name, or ``"<rest>+flip"`` (the rest pose turned upside down about x).

    Example:
      >>> T = pose_matrix("gelatin_box", "default+flip") @ np.linalg.inv(pose_matrix("gelatin_box", "default"))
      >>> np.round(np.diag(T), 6).tolist()
      [1.0, -1.0, -1.0, 1.0]
    """
    obj = objects.load(name)
    if pose.endswith("+flip"):
        return _rx180() @ np.asarray(obj.rest_poses[pose[:-5]])
    return np.asarray(obj.rest_poses[pose])


def _sim_scene(spec: scene.SceneSpec, normal, origin, boxes, name) -> SimScene:
    body = [b for b in spec.bodies if b.label == scene.Label.TARGET][0]
    allv = np.concatenate([np.asarray(p.vertices) for p in body.parts])
    c = 0.5 * (allv.min(0) + allv.max(0))
    parts = tuple(np.asarray(p.vertices, float) - c for p in body.parts)
    return SimScene(parts, float(objects.load(spec.target).mass_kg), c, plane_normal=np.asarray(normal, float),
                    plane_origin=np.asarray(origin, float), boxes=tuple(boxes), name=name)


def _cloud(key, spec: scene.SceneSpec) -> np.ndarray:
    return scene.sample_cloud(key, spec.target, VIEW_POINTS, pose=spec.T_world_object, view=spec.eye,
                              noise=scene.DepthNoise())


def _height(spec) -> float:
    body = [b for b in spec.bodies if b.label == scene.Label.TARGET][0]
    z = np.concatenate([np.asarray(p.vertices)[:, 2] for p in body.parts])
    return float(z.max() - z.min())


def _bounds(d=None, gamma=None):
    b = Bounds.default()
    kw = {}
    if d is not None:
        kw["d"] = d
    if gamma is not None:
        kw["gamma"] = gamma
    b = b.narrowed(**kw) if kw else b
    return np.asarray(b.lower), np.asarray(b.upper)


def _room(cloud, approach, limit_point_along) -> float:
    """Room (m) from the cloud's centroid to the constraint ``limit`` ahead of it along ``approach``."""
    return float(limit_point_along - np.asarray(cloud).mean(0) @ approach)


def _scenario(cloud, n, offset, ref, lo, hi, obst, sim_scene, height, info, room=None) -> Scenario:
    return Scenario(cloud=cloud, plane_normal=n, plane_offset=offset, reference_axis=ref, obstacles=obst, lower=lo,
                    upper=hi, sim_scene=sim_scene, tip_room=room, height_m=height, info=info)


def setup_table(key, name: str, pose: str, yaw: float, hand=None, d_max=None) -> Scenario:
    """Experiment 1: on the open table, slide on the table from any direction.

    ``hand`` and ``d_max`` (defaults: today's hand and :data:`D_MAX`) set the d bounds (:func:`d_bounds`).

    Example:
      >>> s = setup_table(jax.random.key(0), "apple", "default", 0.0)
      >>> s.cloud.shape, s.info, s.tip_room, round(1e3 * s.height_m)
      ((1024, 3), {'scene': 'table'}, None, 84)
    """
    spec = scene.table_scene(name, pose=pose_matrix(name, pose), yaw=yaw)
    cloud = _cloud(key, spec)
    lo, hi = _bounds() if d_max is None else _bounds(d=d_bounds(None, hand, d_max))
    ss = _sim_scene(spec, [0, 0, 1], [0, 0, 0], (), name)
    return _scenario(cloud, np.array([0.0, 0.0, 1.0]), 0.0, np.array([1.0, 0.0, 0.0]), lo, hi, np.zeros((0, 4)), ss,
                     _height(spec), {"scene": "table"})


def setup_wall(key, name: str, pose: str, yaw: float, slide: str, hand=None, d_max=None) -> Scenario:
    """Experiment 2: against the wall y = ``synthetic.WALL_Y``; ``slide`` = "wall" (scoop down the
    wall toward the table) or "table" (scoop on the table toward the wall). ``hand``, ``d_max``:
    the d bounds' hand and upper bound (:func:`d_bounds`; defaults today's).

    Raises:
      ValueError: another ``slide``.

    Example:
      >>> s = setup_wall(jax.random.key(0), "apple", "default", 0.0, "table")
      >>> s.info["scene"], s.obstacles.tolist(), s.tip_room > 0
      ('wall/table', [[0.0, -1.0, 0.0, -0.25]], True)
    """
    spec = scene.wall_scene(name, pose=pose_matrix(name, pose), yaw=yaw)
    cloud = _cloud(key, spec)
    wy = scene.WALL_Y
    wall_box = (np.array([0.0, wy + 0.02, 0.28]), np.array([0.6, 0.02, 0.32]))
    if slide == "wall":
        n, ref = np.array([0.0, -1.0, 0.0]), np.array([0.0, 0.0, -1.0])
        room = _room(cloud, ref, 0.0)  # the table z = 0 is ahead of the tip (along −z)
        d = d_bounds(room, hand, d_max)
        obst = np.array([[0.0, 0.0, 1.0, 0.0]])  # fingers stay above the table
        lo, hi = _bounds(d=d, gamma=GAMMA_CONSTRAINED)
        off = float(n @ [0, wy, 0])
        ss = _sim_scene(spec, n, [0.0, wy, 0.0], (TABLE_BOX,), name)
    elif slide == "table":
        n, ref = np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0])
        room = _room(cloud, ref, wy)
        d = d_bounds(room, hand, d_max)
        obst = np.array([[0.0, -1.0, 0.0, -wy]])  # fingers stay in front of the wall
        lo, hi = _bounds(d=d, gamma=GAMMA_CONSTRAINED)
        off = 0.0
        ss = _sim_scene(spec, n, [0.0, 0.0, 0.0], (wall_box,), name)
    else:
        raise ValueError(f"slide must be 'wall' or 'table', got {slide!r}")
    return _scenario(cloud, n, off, ref, lo, hi, obst, ss, _height(spec),
                     {"scene": f"wall/{slide}", "d_bounds_mm": [1e3 * v for v in d]}, room)


def setup_object(key, name: str, pose: str, yaw: float, hand=None, d_max=None) -> Scenario:
    """Experiment 3a: against the cracker box's −y face; slide down that face (like the wall).
    ``hand``, ``d_max``: as in :func:`setup_wall`.

    Example:
      >>> s = setup_object(jax.random.key(0), "candy_tube", "default", 0.0)
      >>> s.info["scene"], s.plane_normal.tolist(), len(s.sim_scene.boxes)
      ('cracker_box_face', [0.0, -1.0, 0.0], 2)
    """
    spec = scene.object_scene(name, pose=pose_matrix(name, pose), yaw=yaw)
    cloud = _cloud(key, spec)
    fy = 0.03
    other = [b for b in spec.bodies if b.label == scene.Label.OTHER][0]
    V = np.concatenate([np.asarray(p.vertices) for p in other.parts])
    cbox = ((V.min(0) + V.max(0)) / 2, (V.max(0) - V.min(0)) / 2)
    n, ref = np.array([0.0, -1.0, 0.0]), np.array([0.0, 0.0, -1.0])
    room = _room(cloud, ref, 0.0)
    d = d_bounds(room, hand, d_max)
    obst = np.array([[0.0, 0.0, 1.0, 0.0]])
    lo, hi = _bounds(d=d, gamma=GAMMA_CONSTRAINED)
    ss = _sim_scene(spec, n, [0.0, fy, 0.0], (TABLE_BOX, cbox), name)
    return _scenario(cloud, n, float(n @ [0, fy, 0]), ref, lo, hi, obst, ss, _height(spec),
                     {"scene": "cracker_box_face", "d_bounds_mm": [1e3 * v for v in d]}, room)


def box_inner_length(object_extent: float, scoop_length: float) -> float:
    """Inner length (m) along the slide of an open box that holds the object and the hand:
    ``synthetic.OPEN_BOX_INNER``'s 0.40 m, or longer where object + scoop + :data:`BOX_CLEARANCE`
    need it.

    Example:
      >>> round(box_inner_length(0.153, 0.160), 3), round(box_inner_length(0.2, 0.2), 3)
      (0.4, 0.487)
    """
    return max(float(scene.OPEN_BOX_INNER[1]), float(object_extent) + float(scoop_length) + BOX_CLEARANCE)


def _target_extent(spec, axis) -> float:
    body = [b for b in spec.bodies if b.label == scene.Label.TARGET][0]
    v = np.concatenate([np.asarray(p.vertices) for p in body.parts]) @ np.asarray(axis, float)
    return float(v.max() - v.min())


def setup_box(key, name: str, pose: str, yaw: float, hand=None, d_max=None, fit_scoop_length=None) -> Scenario:
    """Experiment 3b: inside the open box against its far wall; slide on the floor toward it.

    ``hand``, ``d_max``: as in :func:`setup_wall`. ``fit_scoop_length`` (m): size the box so that
    a hand with a scoop this long fits behind the object (:func:`box_inner_length`; the box stays
    centred on the origin, so the object, against the far wall, moves with it); None keeps
    ``synthetic.OPEN_BOX_INNER``. A design study passes its longest scoop, so that every design
    meets the same box.

    Example:
      >>> s = setup_box(jax.random.key(0), "candy_tube", "default", 0.0)
      >>> s.info["scene"], s.plane_offset, len(s.obstacles), len(s.sim_scene.boxes)
      ('open_box', 0.01, 4, 4)
    """
    inner = tuple(scene.OPEN_BOX_INNER)
    spec = scene.box_scene(name, pose=pose_matrix(name, pose), yaw=yaw)
    if fit_scoop_length is not None:
        ly = box_inner_length(_target_extent(spec, [0.0, 1.0, 0.0]), fit_scoop_length)
        if ly > inner[1]:
            inner = (inner[0], ly, inner[2])  # the longer box
            spec = scene.box_scene(name, pose=pose_matrix(name, pose), yaw=yaw, inner=inner)
    cloud = _cloud(key, spec)
    lx, ly, h = inner
    w = scene.OPEN_BOX_WALL
    X, Y = lx / 2, ly / 2
    zc, hz = w + h / 2, h / 2
    walls = (
        (np.array([0.0, Y + w / 2, zc]), np.array([X + w, w / 2, hz])),
        (np.array([0.0, -Y - w / 2, zc]), np.array([X + w, w / 2, hz])),
        (np.array([X + w / 2, 0.0, zc]), np.array([w / 2, Y, hz])),
        (np.array([-X - w / 2, 0.0, zc]), np.array([w / 2, Y, hz])),
    )
    n, ref = np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0])
    room = _room(cloud, ref, Y)
    d = d_bounds(room, hand, d_max)
    obst = np.array([[0.0, -1.0, 0.0, -Y], [0.0, 1.0, 0.0, -Y], [-1.0, 0.0, 0.0, -X], [1.0, 0.0, 0.0, -X]])
    lo, hi = _bounds(d=d, gamma=GAMMA_CONSTRAINED)
    ss = _sim_scene(spec, n, [0.0, 0.0, w], walls, name)
    info = {"scene": "open_box", "d_bounds_mm": [1e3 * v for v in d]}
    if fit_scoop_length is not None:
        info["box_inner_mm"] = [1e3 * v for v in inner]
    return _scenario(cloud, n, float(w), ref, lo, hi, obst, ss, _height(spec), info, room)


SETUPS = {"table": setup_table, "wall": setup_wall, "object": setup_object, "box": setup_box}
"""The scene kinds by name: ``setup(key, name, pose, yaw, **setup_kw, hand=, d_max=) -> Scenario``."""


@dataclasses.dataclass(frozen=True)
class TrialSpec:
    """The recipe of one trial: an id, the scene kind and its arguments, the objective and seeds.

    Example:
      >>> s = TrialSpec("exp1/apple/0", "exp1", "apple", "default", 0.0, "table", seed=3)
      >>> s.cloud_key_seed, s.objective
      (3, 'fo2')
    """

    id: str
    """Unique id of the trial (the key of its record)."""
    group: str
    """The condition it belongs to (e.g. ``"exp2_wall"``)."""
    name: str
    """Object name (``scoopjax.data.objects``)."""
    pose: str
    """Rest pose name, or ``"<rest>+flip"`` (:func:`pose_matrix`)."""
    yaw: float
    """Yaw of the object about world z (rad)."""
    setup: str
    """Scene kind, a key of :data:`SETUPS`."""
    objective: str = "fo2"
    """The planner's objective, ``"fo1"`` or ``"fo2"``."""
    seed: int = 0
    """Seeds the planner's key (and the view cloud unless ``cloud_seed`` is set)."""
    setup_kw: tuple = ()
    """Extra ``(name, value)`` arguments of the scene kind (e.g. ``(("slide", "wall"),)``)."""
    cloud_seed: int | None = None
    """Seeds the view cloud (Table I keeps one cloud per object across runs)."""

    @property
    def cloud_key_seed(self) -> int:
        """The seed of the view cloud's key: ``cloud_seed``, else ``seed``.

        Example:
          >>> TrialSpec("a", "g", "apple", "default", 0.0, "table", seed=3, cloud_seed=7).cloud_key_seed
          7
        """
        return self.seed if self.cloud_seed is None else self.cloud_seed

    def scenario(self, hand=None, d_max: float | None = None) -> Scenario:
        """Build the trial's :class:`Scenario` (its view cloud from ``fold_in(key(cloud_key_seed), 1)``).

        ``hand``, ``d_max``: the d bounds' hand and upper bound (:func:`d_bounds`; None: today's).

        Example:
          >>> sc = TrialSpec("table/apple/0", "table", "apple", "default", 0.0, "table", seed=3).scenario()
          >>> sc.label, sc.cloud.shape
          ('table/apple/0', (1024, 3))
        """
        kw = {k: v for k, v in (("hand", hand), ("d_max", d_max)) if v is not None}
        key = jax.random.fold_in(jax.random.key(self.cloud_key_seed), 1)
        sc = SETUPS[self.setup](key, self.name, self.pose, self.yaw, **dict(self.setup_kw), **kw)
        return dataclasses.replace(sc, label=self.id)
