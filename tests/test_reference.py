"""The JAX model (``scoopjax.planning.planner.evaluate``) against the independent NumPy reference.

``tests/reference.py`` re-implements, in float64 and from the words of ``docs/model.md`` and the
docstring of ``scoopjax/model/contact.py``, the plane frame, the forward kinematics, feasibility, the
closing loop, the contacts, SynGrasp's grasp matrix and GII, the footprint and the fitness. Here
both run on the same (float32-rounded) synthetic clouds at the same decision vectors.

Agreement, defined precisely (the issue's criteria):

* **feasibility** equal;
* **contacts up to one closing step**: the same set of touching links (the same (finger, link)
  pairs), and every final joint angle within one closing step (0.05 rad) plus float32 noise; a
  case is an *exact* match when, in addition, every link's contact is the same cloud point and
  every joint angle agrees to float32 noise (the tests also require most cases to be exact);
* **GII** within ``ATOL_GII``; fitness (fo2) within ``ATOL_GII`` + the area tolerance;
* **area ratio** within ``RTOL_AREA`` of the object's footprint (see ``_area_tol``).
"""

from __future__ import annotations

import functools
import inspect
import math

import numpy as np
import pytest

try:  # tests/ is on sys.path under pytest's default import mode
    import reference as ref
except ImportError:  # pragma: no cover
    from tests import reference as ref

from scoopjax.model.config import ModelConfig
from scoopjax.model.hand import HandParams
from scoopjax.planning import planner

# --- Tolerances (each with its reason) ----------------------------------------------------------
STEP = 0.05
"""The closing step (rad): ``ModelConfig().closing_step``, checked below."""
ATOL_Q_FLOAT = 1e-5
"""Joint angles that agree exactly: float32 sums of ≤ 21 steps of 0.05 rad (error ~1e-7)."""
ATOL_Q_STEP = STEP + ATOL_Q_FLOAT
"""'Up to one closing step': a link may stop one sweep earlier or later in float32."""
ATOL_POINT_M = 1e-5
"""The same cloud point: float32 transforms of ~0.2 m coordinates (~1e-7 m) ≪ point spacing (mm)."""
ATOL_GII = 1e-4
"""The issue's GII tolerance (GII is ~0.003–0.03 in mm units; float32 SVD adds ~1e-7)."""
RTOL_AREA = 0.01
"""The issue's area tolerance, relative to the object's whole footprint (see ``_area_tol``)."""
RTOL_AREA_ANALYTIC = 0.05
"""docs/model.md: the footprint 'should be within 5 % of the analytic footprint'."""
MIN_FINGER_CASES = 0.7
"""At least this fraction of the cases must have finger contacts, or the comparison is weak."""
MIN_EXACT_CASES = 0.9
"""At least this fraction of the cases must match exactly (not only up to one step)."""

N_POINTS = 512
"""Points per synthetic cloud (and ``ModelConfig.n_points``, so nothing is resampled)."""
SEED = 20240611
N_RANDOM = 3
"""Cases per object drawn uniformly within the default bounds."""
CONFIG = ModelConfig(n_points=N_POINTS)
HAND = HandParams()
DIMS = ref.Dims.from_hand(HAND)

LO = np.array([-math.pi, 0.0, 0.0, -math.pi, math.radians(-20)])
HI = np.array([0.0, math.pi, 0.080, math.pi, math.radians(20)])
"""The default bounds of x = [θR, θL, d, γ, α] (rad, rad, m, rad, rad), docs/model.md."""


# --- Synthetic clouds (sampled uniformly over their surfaces, in a local frame with the plane
# z = 0, then placed in the world by a rotation) --------------------------------------------------


def _box_surface(rng: np.random.Generator, n: int, a: float, b: float, c: float) -> np.ndarray:
    """(n, 3) points on the surface of [−a/2, a/2] × [−b/2, b/2] × [0, c], uniform by area."""
    areas = np.array([b * c, b * c, a * c, a * c, a * b, a * b])
    face = rng.choice(6, size=n, p=areas / areas.sum())
    u, v = rng.uniform(-0.5, 0.5, n), rng.uniform(-0.5, 0.5, n)
    p = np.empty((n, 3))
    for k, (sign, axis) in enumerate([(-1, 0), (1, 0), (-1, 1), (1, 1), (-1, 2), (1, 2)]):
        m = face == k
        half = np.array([a, b, c]) / 2
        if axis == 0:
            q = np.column_stack([np.full(m.sum(), sign * half[0]), u[m] * b, (v[m] + 0.5) * c])
        elif axis == 1:
            q = np.column_stack([u[m] * a, np.full(m.sum(), sign * half[1]), (v[m] + 0.5) * c])
        else:
            q = np.column_stack([u[m] * a, v[m] * b, np.full(m.sum(), 0.0 if sign < 0 else c)])
        p[m] = q
    return p


def _cylinder_surface(rng: np.random.Generator, n: int, r: float, h: float) -> np.ndarray:
    """(n, 3) points on a closed cylinder of radius r along z, z ∈ [−h/2, h/2], uniform by area."""
    side, cap = 2 * math.pi * r * h, math.pi * r * r
    part = rng.choice(3, size=n, p=np.array([side, cap, cap]) / (side + 2 * cap))
    phi = rng.uniform(0, 2 * math.pi, n)
    rho = np.where(part == 0, r, r * np.sqrt(rng.uniform(0, 1, n)))
    z = np.where(part == 0, rng.uniform(-h / 2, h / 2, n), np.where(part == 1, -h / 2, h / 2))
    return np.column_stack([rho * np.cos(phi), rho * np.sin(phi), z])


def _sphere_surface(rng: np.random.Generator, n: int, r: float) -> np.ndarray:
    """(n, 3) points on a sphere of radius r resting on z = 0."""
    v = rng.normal(size=(n, 3))
    return r * v / np.linalg.norm(v, axis=1, keepdims=True) + [0.0, 0.0, r]


def _tilt(deg_x: float, deg_y: float) -> np.ndarray:
    """World rotation of a scene whose plane was z = 0 (so the plane normal is its third column)."""
    return ref.rot_y(math.radians(deg_y)) @ ref.rot_x(math.radians(deg_x))


def make_object(name: str) -> tuple[np.ndarray, np.ndarray, float]:
    """``(cloud_world, plane_normal, analytic_footprint_m2)`` of a named synthetic object.

    The cloud is rounded to float32 (what JAX sees) and returned as float64 for the reference.
    """
    rng = np.random.default_rng([SEED, sum(map(ord, name))])
    if name == "sphere":  # r = 37.5 mm, an apple
        local, area, tilt = _sphere_surface(rng, N_POINTS, 0.0375), math.pi * 0.0375**2, _tilt(0, 0)
    elif name == "box":  # 70 × 50 × 55 mm, yawed 25° on a tilted table
        local = _box_surface(rng, N_POINTS, 0.070, 0.050, 0.055) @ ref.rot_z(math.radians(25)).T
        area, tilt = 0.070 * 0.050, _tilt(10, -15)
    elif name == "standing_cylinder":  # a can, r = 35 mm, 110 mm tall (above the fingers)
        local = _cylinder_surface(rng, N_POINTS, 0.035, 0.110) + [0, 0, 0.055]
        area, tilt = math.pi * 0.035**2, _tilt(0, 0)
    elif name == "lying_cylinder":  # r = 30 mm, 120 mm long, axis along the local y
        c = _cylinder_surface(rng, N_POINTS, 0.030, 0.120)
        local = c[:, [0, 2, 1]] + [0, 0, 0.030]  # swap y and z: the axis along y
        area, tilt = 0.060 * 0.120, _tilt(-20, 5)
    elif name == "small_cube":  # 30 mm
        local, area, tilt = _box_surface(rng, N_POINTS, 0.030, 0.030, 0.030), 0.030**2, _tilt(0, 0)
    else:
        raise KeyError(name)
    world = local @ tilt.T + [0.3, -0.1, 0.02]
    return world.astype(np.float32).astype(np.float64), tilt[:, 2], area


OBJECTS = ("sphere", "box", "standing_cylinder", "lying_cylinder", "small_cube")

PICKED = {
    # Hand-picked x that touch the object (from the reference), as (θR°, θL°, d mm, γ°, α°).
    "sphere": [(-76.7, 30.6, 10.2, -19.8, 0.2), (-49.1, 109.5, 31.7, 44.0, 19.6),
               (-55.3, 27.2, 0.5, -110.7, 7.7), (-83.6, 44.3, 3.9, 168.4, -11.4),
               (-41.2, 98.7, 31.0, -98.9, -8.0),
               (-30.0, 30.0, -45.0, 10.0, 0.0)],  # the sphere inside the palm: infeasible
    "box": [(-3.8, 63.3, 32.1, -78.5, 12.1), (-4.6, 51.6, 16.4, 79.4, 0.9),
            (-44.7, 24.4, 7.8, 136.3, -12.1), (-37.4, 33.1, 49.4, -33.7, -3.3),
            (-58.7, 83.1, 20.1, -58.3, 13.1)],
    "standing_cylinder": [(-26.8, 51.8, 17.9, -41.0, -2.7), (-21.7, 25.3, 9.4, -80.0, -7.8),
                          (-98.3, 76.7, 30.3, -73.3, 5.4), (-94.6, 6.7, 30.2, 23.2, 6.9),
                          (-6.0, 41.0, 37.6, -33.9, -5.0)],
    "lying_cylinder": [(-30.0, 15.1, 15.4, 178.5, 2.4), (-70.0, 36.0, 5.1, 149.6, -12.6),
                       (-16.7, 37.8, 24.8, 144.8, -5.6), (-28.0, 40.1, 3.5, 15.3, 4.9),
                       (-91.1, 45.1, 21.9, 78.7, 17.5),
                       # the cylinder's end against the palm: a palm contact; 3 mm closer: in it
                       (-40.0, 40.0, -18.0, 90.0, 0.0), (-20.0, 60.0, -19.5, -90.0, 0.0),
                       (-40.0, 40.0, -21.0, 90.0, 0.0)],
    # re-picked for the 180 mm fingers (issue 26), whose tips meet the scoop before a small cube
    "small_cube": [(-99.5, 66.9, 46.5, 161.2, 15.6), (-33.0, 29.0, 73.9, 141.7, 6.7),
                   (-32.9, 24.3, 43.6, 84.1, -3.9), (-19.5, 22.0, 28.9, -1.9, -15.3),
                   (-48.4, 151.0, 20.4, -146.6, 3.4)],
}


def _x_from_picked(row: tuple[float, ...]) -> np.ndarray:
    """(5,) x in rad and m from a (θR°, θL°, d mm, γ°, α°) row."""
    tr, tl, d, g, a = row
    return np.array([math.radians(tr), math.radians(tl), d * 1e-3, math.radians(g), math.radians(a)])


def case_xs(name: str) -> np.ndarray:
    """(n_cases, 5) decision vectors of an object: uniform in the bounds, then hand-picked."""
    rng = np.random.default_rng([SEED, 1 + OBJECTS.index(name)])
    rand = rng.uniform(LO, HI, size=(N_RANDOM, 5))
    picked = np.array([_x_from_picked(r) for r in PICKED[name]])
    return np.concatenate([rand, picked]).astype(np.float32).astype(np.float64)


MAX_CASES = max(N_RANDOM + len(v) for v in PICKED.values())
"""JAX batches are padded to this size so every object shares one compiled program."""


def obstacles_world(name: str, normal: np.ndarray) -> np.ndarray:
    """(1, 4) obstacle plane [n, c] in the world (free where n·p ≥ c): a wall beside the box,
    otherwise a plane 1 m below the table that nothing reaches (same shape: one compile)."""
    if name == "box":  # a wall 70 mm from the box centre, 35 mm beyond its local +x face
        tilt = _tilt(10, -15)
        n_w = tilt @ np.array([-1.0, 0.0, 0.0])
        p_w = tilt @ np.array([0.070, 0.0, 0.0]) + [0.3, -0.1, 0.02]
        return np.array([[*n_w, n_w @ p_w]])
    n_w = np.asarray(normal, float)
    return np.array([[*n_w, n_w @ np.array([0.3, -0.1, 0.02]) - 1.0]])


@functools.lru_cache(maxsize=None)
def object_data(name: str):
    """Cloud, reference frame and footprint, and the JAX results of every case of an object."""
    world, normal, analytic = make_object(name)
    pc = ref.to_plane_frame(world, normal)
    fp = ref.footprint(pc.points)
    xs = case_xs(name)
    obs_w = obstacles_world(name, normal)
    R, o = pc.T_world_plane[:3, :3], pc.T_world_plane[:3, 3]
    obs_p = np.column_stack([obs_w[:, :3] @ R, obs_w[:, 3] - obs_w[:, :3] @ o])  # to P
    padded = np.concatenate([xs, np.repeat(xs[:1], MAX_CASES - len(xs), axis=0)])
    out = planner.evaluate(
        padded.astype(np.float32), world.astype(np.float32), normal.astype(np.float32),
        config=CONFIG, obstacles=obs_w.astype(np.float32),
    )
    keys = ("fitness", "gii", "area_ratio", "feasible", "contact_points", "contact_mask", "q")
    jax_out = {k: np.asarray(getattr(out, k))[: len(xs)] for k in keys}
    return dict(world=world, normal=normal, analytic=analytic, pc=pc, fp=fp, xs=xs, obs_p=obs_p, jax=jax_out)


@functools.lru_cache(maxsize=None)
def reference_case(name: str, i: int) -> ref.Evaluation:
    """The reference evaluation of case i of an object."""
    d = object_data(name)
    return ref.evaluate(d["xs"][i], d["pc"], d["fp"], DIMS, step=STEP, obstacles_plane=d["obs_p"])


def _area_tol(name: str) -> float:
    """Absolute area-ratio tolerance: RTOL_AREA of the whole footprint over A_tot (a relative 1 %
    whenever the footprint lies on the scoop, and never a vanishing one when it barely does)."""
    return RTOL_AREA * object_data(name)["fp"].area / DIMS.scoop_area


def compare(name: str, i: int) -> dict:
    """Everything compared for case i (JAX vs reference), as numbers."""
    d = object_data(name)
    jx, e, n = d["jax"], reference_case(name, i), DIMS.n_phalanges
    T_world_hand = d["pc"].T_world_plane @ e.T_plane_hand
    touch_jax = jx["contact_mask"][i, : 2 * n].reshape(2, n)
    ref_pts = ref.apply(T_world_hand, np.nan_to_num(e.finger_contacts_h.reshape(-1, 3)))
    dpt = np.linalg.norm(ref_pts - jx["contact_points"][i, : 2 * n], axis=1)[e.closed.touch.reshape(-1)]
    same_links = bool(np.array_equal(touch_jax, e.closed.touch))
    dq = float(np.max(np.abs(jx["q"][i] - e.closed.q)))
    return dict(
        feasible=(bool(jx["feasible"][i]), e.feasible),
        same_links=same_links,
        dq=dq,
        dpoint=float(dpt.max(initial=0.0)),
        exact=same_links and bool(np.all(dpt < ATOL_POINT_M)) and dq <= ATOL_Q_FLOAT,
        gii=(float(jx["gii"][i]), e.gii),
        area=(float(jx["area_ratio"][i]), e.area_ratio),
        fo2=(float(jx["fitness"][i]), e.fo2),
        fingers=bool(e.closed.touch.any()),
        support=(bool(jx["contact_mask"][i, 2 * n]), e.has_support),
        palm=(bool(jx["contact_mask"][i, 2 * n + 1]), e.has_palm),
        blocked=bool(e.closed.blocked.any()),
    )


CASES = [(name, i) for name in OBJECTS for i in range(N_RANDOM + len(PICKED[name]))]


# --- Tests -------------------------------------------------------------------------------------


def test_settings_match_the_jax_defaults():
    """The reference runs with the JAX model's step and dimensions (else nothing below means much)."""
    assert CONFIG.closing_step == STEP
    sig = inspect.signature(ref.support_contact).parameters
    assert CONFIG.support_footprint is sig["footprint"].default
    assert CONFIG.hidden_contact_tol == sig["gap"].default and CONFIG.contact_margin == sig["margin"].default
    assert DIMS == ref.Dims.from_hand(HandParams())
    assert math.isclose(DIMS.flex_max, HAND.flex_max)


def test_plane_frame_matches_jax():
    """Both sides see the same object in P: the reference's own plane frame vs cloud.prepare."""
    import jax.numpy as jnp

    from scoopjax.model import cloud

    for name in OBJECTS:
        d = object_data(name)
        oc = cloud.prepare(jnp.asarray(d["world"], jnp.float32), jnp.asarray(d["normal"], jnp.float32),
                           n_points=N_POINTS)
        np.testing.assert_allclose(np.asarray(oc.points_plane), d["pc"].points, atol=ATOL_POINT_M)
        np.testing.assert_allclose(np.asarray(oc.center_plane), d["pc"].center, atol=ATOL_POINT_M)


def test_reference_fk_matches_jax_fk():
    """The reference's transform-product FK equals scoopjax.model.hand.finger_points_h (float32)."""
    from scoopjax.model import hand as hand_lib

    rng = np.random.default_rng(SEED)
    for _ in range(20):
        theta = rng.uniform([-math.pi, 0.0], [0.0, math.pi])
        q = rng.uniform(0.0, DIMS.flex_max, size=(2, DIMS.n_phalanges))
        alpha = rng.uniform(-0.35, 0.35)
        want = ref.apply(ref.T_hand_upper(alpha), ref.fingers_u(theta, q, DIMS))
        got = np.asarray(hand_lib.finger_points_h(theta.astype(np.float32), q.astype(np.float32),
                                                  np.float32(alpha), HAND))
        np.testing.assert_allclose(got, want, atol=ATOL_POINT_M)


def test_reference_fk_follows_the_ssg_description():
    """docs/model.md: straight fingers along +x at z = 85 mm, y = ∓50 mm; θR = −90° flexes toward +y,
    θL = +90° toward −y; θ = 0 flexes toward the scoop (−z)."""
    q0 = np.zeros((2, 4))
    j = ref.fingers_u(np.zeros(2), q0, DIMS)
    np.testing.assert_allclose(j[0, -1], [0.180, -0.050, 0.085], atol=1e-12)
    np.testing.assert_allclose(j[1, -1], [0.180, 0.050, 0.085], atol=1e-12)
    bent = np.full((2, 4), 0.3)
    j = ref.fingers_u(np.radians([-90.0, 90.0]), bent, DIMS)
    assert j[0, -1, 1] > -0.050 + 0.01 and j[1, -1, 1] < 0.050 - 0.01
    np.testing.assert_allclose(j[:, :, 2], 0.085, atol=1e-12)
    j = ref.fingers_u(np.zeros(2), bent, DIMS)
    assert np.all(j[:, -1, 2] < 0.085 - 0.01)


@pytest.mark.parametrize("name,i", CASES, ids=[f"{n}-{i}" for n, i in CASES])
def test_case_matches_reference(name, i):
    """Feasibility, touching links, joint angles (≤ one step), contact set and GII agree."""
    c = compare(name, i)
    assert c["feasible"][0] == c["feasible"][1], c
    assert c["same_links"], c
    assert c["dq"] <= ATOL_Q_STEP, c
    assert c["support"][0] == c["support"][1] and c["palm"][0] == c["palm"][1], c
    assert abs(c["gii"][0] - c["gii"][1]) <= ATOL_GII, c
    # fo2's zero rule (docs/model.md, rule 5) and its GII part; its area part is tested separately.
    assert (c["fo2"][0] > 0) == (c["fo2"][1] > 0), c
    if c["fo2"][1] > 0:
        assert abs((c["fo2"][0] - c["area"][0]) - (c["fo2"][1] - c["area"][1])) <= ATOL_GII, c


def test_cases_are_strong_and_mostly_exact():
    """Most cases touch with a finger, some are infeasible, some have palm contacts, wall blocks
    occur, and almost all match exactly (same points, same angles), not only up to one step."""
    cs = [compare(n, i) for n, i in CASES]
    assert len(cs) >= 20
    assert np.mean([c["fingers"] for c in cs]) >= MIN_FINGER_CASES
    assert np.mean([c["exact"] for c in cs]) >= MIN_EXACT_CASES
    assert any(not c["feasible"][1] for c in cs) and any(c["palm"][1] for c in cs)
    assert sum(c["gii"][1] > 0 for c in cs) >= 15


def test_wall_obstacle_changes_the_reference_closing():
    """The box's wall plane stops a finger in at least one case (so obstacles are exercised)."""
    d = object_data("box")
    changed = 0
    for i in range(len(d["xs"])):
        free = ref.evaluate(d["xs"][i], d["pc"], d["fp"], DIMS, step=STEP)
        changed += not np.array_equal(free.closed.q, reference_case("box", i).closed.q)
    assert changed >= 1


@pytest.mark.parametrize("name", OBJECTS)
def test_reference_footprint_within_5pc_of_analytic(name):
    """docs/model.md: the closed footprint is within 5 % of the analytic one on these shapes."""
    d = object_data(name)
    assert abs(d["fp"].area / d["analytic"] - 1.0) <= RTOL_AREA_ANALYTIC



@pytest.mark.parametrize("name", [n for n in OBJECTS])
def test_area_ratio_matches_reference(name):
    """A_scoop/A_tot of every case of an object within RTOL_AREA of the object's footprint."""
    d = object_data(name)
    err = [abs(d["jax"]["area_ratio"][i] - reference_case(name, i).area_ratio) for i in range(len(d["xs"]))]
    assert max(err) <= _area_tol(name), (max(err), _area_tol(name))


@pytest.mark.parametrize("name", [n for n in OBJECTS])
def test_footprint_area_matches_reference(name):
    """The whole footprint (objective.footprint on cloud.prepare's P points) within RTOL_AREA."""
    import jax.numpy as jnp

    from scoopjax.model import cloud, objective

    d = object_data(name)
    oc = cloud.prepare(jnp.asarray(d["world"], jnp.float32), jnp.asarray(d["normal"], jnp.float32), n_points=N_POINTS)
    fp = objective.footprint(oc.points_plane, oc.mask, CONFIG)
    assert abs(float(fp.area) / d["fp"].area - 1.0) <= RTOL_AREA
    assert abs(float(fp.closing_radius) - d["fp"].radius) <= ATOL_POINT_M  # the same R (not the cause)
