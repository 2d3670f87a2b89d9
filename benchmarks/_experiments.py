"""Shared machinery of the paper-reproduction benchmarks (issue 6).

* :class:`Trials` — a JSONL file of per-trial records, appended as trials finish; a rerun skips
  the trial ids already in it (an interrupted run loses nothing).
* :func:`plan_many` — plan a list of problems in fixed-size vmapped batches (one compiled program
  per objective for *all* experiments: per-problem plane normal, offset, γ axis and bounds are
  traced; obstacles are padded to ``N_OBSTACLES`` planes).
* Scene setups of Experiments 1–3 (:func:`setup_table`, :func:`setup_wall`, :func:`setup_object`,
  :func:`setup_box`): the object's world pose from ``scoopjax.scene``, a partial, noisy view cloud
  from ``scene.sample_cloud``, the planner inputs, and the matching ``sim.SimScene``.
* :func:`run_trials` — plan, simulate with C MuJoCo, append; :func:`write_summary`, machine info,
  git commit, rich progress bar.

Units: SI inside; records carry degrees and millimetres in fields whose names say so.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import functools
import json
import math
import os
import pathlib
import platform
import subprocess
import time
from typing import Any, Callable, Iterable, Sequence

import jax
import jax.numpy as jnp
import numpy as np

import scoopjax
from scoopjax.data import objects
from scoopjax.data import synthetic as scene
from scoopjax.planning import planner as _planner
from scoopjax.sim import SimScene, simulate_batch

ROOT = pathlib.Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
N_OBSTACLES = 4
"""Obstacle planes per problem (unused ones are far-away dummies) so every call shares a shape."""
_DUMMY_PLANE = [0.0, 0.0, 1.0, -10.0]  # free side z ≥ −10 m: never binds
VIEW_POINTS = 1024
"""Points drawn from the camera's view of the object (before the planner's resampling)."""


# ----------------------------------------------------------------------------------------------
# Bookkeeping: JSONL, summary, machine, progress
# ----------------------------------------------------------------------------------------------


class Trials:
    """Append-only JSONL of trial records keyed by ``record["id"]``."""

    def __init__(self, path: pathlib.Path):
        self.path = pathlib.Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.records: dict[str, dict] = {}
        if self.path.exists():
            for line in self.path.read_text().splitlines():
                line = line.strip()
                if not line:
                    continue
                try:
                    r = json.loads(line)
                except json.JSONDecodeError:  # a line cut by an interrupted write
                    continue
                self.records[r["id"]] = r

    def done(self, trial_id: str) -> bool:
        return trial_id in self.records

    def append(self, record: dict) -> None:
        line = json.dumps(record, allow_nan=False)  # NaN is not JSON: undefined values are null
        with self.path.open("a") as f:
            f.write(line + "\n")
            f.flush()
            os.fsync(f.fileno())
        self.records[record["id"]] = record

    def all(self, prefix: str = "") -> list[dict]:
        return [r for k, r in self.records.items() if k.startswith(prefix)]


def git_commit() -> str:
    """HEAD, with ``+dirty`` when tracked code (benchmarks/*.py, scoopjax/) differs from it."""
    try:
        c = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True, check=True).stdout.strip()
        return c + ("+dirty" if dirty_files() else "")
    except Exception:  # noqa: BLE001 - not a git checkout
        return "unknown"


def dirty_files() -> list[str]:
    """Tracked code files modified relative to HEAD (untracked files are ignored)."""
    try:
        r = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--", "benchmarks", "scoopjax"],
                           cwd=ROOT, capture_output=True, text=True).stdout
        return [ln[3:] for ln in r.splitlines() if ln.strip()]
    except Exception:  # noqa: BLE001
        return []


def machine_info() -> dict:
    import mujoco

    mem = None
    try:
        with open("/proc/meminfo") as f:
            mem = round(int(f.readline().split()[1]) / 2**20, 1)
    except OSError:
        pass
    cpu = platform.processor()
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "hostname": platform.node(), "platform": platform.platform(), "cpu": cpu,
        "cpu_count": os.cpu_count(), "mem_gib": mem, "python": platform.python_version(),
        "jax": jax.__version__, "jax_devices": [str(d) for d in jax.devices()], "mujoco": mujoco.__version__,
        "scoopjax": scoopjax.__version__,
    }


def write_summary(out: pathlib.Path, name: str, summary: dict) -> pathlib.Path:
    recs = summary.pop("_records", None)
    if recs is not None:  # compute time of the trials themselves (a resumed rerun's wall time is ~0)
        summary["trials_compute_s"] = {
            "plan_s": float(sum(r.get("plan_s_per_trial", 0.0) for r in recs)),
            "sim_s": float(sum(r.get("sim_s_per_trial", 0.0) for r in recs)),
        }
    summary = {"benchmark": name, "git_commit": git_commit(), "dirty_files": dirty_files(), "machine": machine_info(),
               "written": _dt.datetime.now().isoformat(timespec="seconds"), **summary}
    p = pathlib.Path(out) / f"{name}_summary.json"
    from scoopjax.io import atomic_path

    with atomic_path(p) as t:  # a reader never sees half a summary
        t.write_text(json.dumps(summary, indent=2, default=_json_default) + "\n")
    return p


def _json_default(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if dataclasses.is_dataclass(o):
        return dataclasses.asdict(o)
    return str(o)


def progress():
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    return Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                    TimeRemainingColumn(), transient=False)


def mean_std(v: Iterable[float]) -> tuple[float, float]:
    a = np.asarray(list(v), float)
    if a.size == 0:
        return float("nan"), float("nan")
    return float(a.mean()), float(a.std(ddof=1)) if a.size > 1 else 0.0


def reason_kind(reason: str) -> str:
    """The simulator's failure reason without its numbers (for tallies)."""
    import re

    return re.sub(r"-?\d+(\.\d+)?", "#", reason.split(":")[0]).strip()


def frac(k: int, n: int) -> str:
    return f"{k}/{n}"


# ----------------------------------------------------------------------------------------------
# Planning in fixed-size batches
# ----------------------------------------------------------------------------------------------


@dataclasses.dataclass
class Problem:
    """One planning problem (SI, world frame)."""

    cloud: np.ndarray
    normal: np.ndarray
    offset: float
    reference_axis: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    obstacles: np.ndarray  # (K ≤ N_OBSTACLES, 4)


@functools.lru_cache(maxsize=8)
def _batched(config, search, objective):
    # scoopjax.plan_batch shares the plane offset, γ reference axis, bounds and obstacles across
    # its batch; these experiments need them per problem, so the planner core is vmapped here.
    # The hand is a traced argument shared by the batch: another HandParams of the same static
    # phalanx count and flexion limit reuses the compiled program.
    core = functools.partial(_planner.plan_core, config=config, search=search, objective=objective)
    return jax.jit(jax.vmap(core, in_axes=(0, 0, 0, 0, 0, 0, 0, 0, 0, None)))


def plan_many(keys, problems: Sequence[Problem], *, objective: str, config, search, batch: int,
              on_batch: Callable[[int], None] | None = None, hand=None) -> list[dict]:
    """Plan every problem; returns ``Plan.to_dict()`` dicts plus ``plan_s`` (amortised seconds).

    Problems are padded to a multiple of ``batch`` (repeats of the last one, discarded) so that a
    single compiled program serves every call with the same config. ``hand`` (default
    ``HandParams()``) is the planning model's hand for every problem (a traced argument: no
    recompile for other values).
    """
    hand = scoopjax.HandParams() if hand is None else hand
    fn = _batched(config, search, objective)
    out: list[dict] = []
    keys = jnp.stack(list(keys)) if isinstance(keys, (list, tuple)) else keys
    for s in range(0, len(problems), batch):
        chunk = list(problems[s:s + batch])
        kchunk = keys[s:s + batch]
        n_real = len(chunk)
        while len(chunk) < batch:
            chunk.append(chunk[-1])
        kchunk = jnp.concatenate([kchunk, jnp.repeat(kchunk[-1:], batch - n_real, axis=0)]) if n_real < batch else kchunk
        P, M, N, C, R, O, LO, HI = [], [], [], [], [], [], [], []
        for pr in chunk:
            pts, n = _planner.cloud_lib.validate(pr.cloud, pr.normal, reference_axis=pr.reference_axis)
            idx, m = _planner.cloud_lib.resample_indices(len(pts), config.n_points)
            P.append(pts[idx]); M.append(m); N.append(n)
            C.append(np.float32(pr.offset)); R.append(np.asarray(pr.reference_axis, np.float32))
            obs = _planner.cloud_lib.validate_obstacles(pr.obstacles if len(pr.obstacles) else None)
            pad = np.asarray([_DUMMY_PLANE] * (N_OBSTACLES - len(obs)), np.float32).reshape(-1, 4)
            O.append(np.concatenate([obs, pad]).astype(np.float32))
            b = _planner.check_bounds(_planner.Bounds(lower=jnp.asarray(pr.lower, jnp.float32),
                                                     upper=jnp.asarray(pr.upper, jnp.float32)))
            LO.append(np.asarray(b.lower)); HI.append(np.asarray(b.upper))
        t0 = time.perf_counter()
        plans = fn(kchunk, np.stack(P), np.stack(M), np.stack(N), np.stack(C), np.stack(R), np.stack(O),
                   np.stack(LO), np.stack(HI), hand)
        plans = jax.block_until_ready(plans)
        dt = (time.perf_counter() - t0) / batch
        for i in range(n_real):
            d = jax.tree_util.tree_map(lambda a: a[i], plans).to_dict()
            d["plan_s"] = dt
            out.append(d)
        if on_batch:
            on_batch(n_real)
    return out


# ----------------------------------------------------------------------------------------------
# Scene setups (Experiments 1, 2, 3)
# ----------------------------------------------------------------------------------------------

TABLE_BOX = (np.array([0.0, 0.0, -0.02]), np.array([0.6, 0.45, 0.02]))
"""The table as a static box (when the sliding plane is not the table)."""


@dataclasses.dataclass
class Setup:
    """Planner inputs and the simulated scene of one trial."""

    problem: Problem
    sim_scene: SimScene
    height_m: float
    """Object height above its support (along world z), m."""
    info: dict
    tip_room: float | None = None
    """Room ahead of the object centre to the constraint the scoop tip must not pass, along the
    approach (m); None on the open table. The d bounds of a design follow from it
    (:func:`d_bounds`)."""


def _rx180() -> np.ndarray:
    T = np.eye(4)
    T[1, 1] = T[2, 2] = -1.0
    return T


def _rz(a: float) -> np.ndarray:
    T = np.eye(4)
    c, s = math.cos(a), math.sin(a)
    T[:2, :2] = [[c, -s], [s, c]]
    return T


def pose_matrix(name: str, pose: str) -> np.ndarray:
    """A rest pose by name, or ``"<rest>+flip"`` (the rest pose turned upside down about x)."""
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
    b = scoopjax.Bounds.default()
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


def d_bounds(room: float | None, hand=None, d_max: float | None = None) -> tuple[float, float]:
    """d bounds (m) of a hand: [0, d_max] on the open table; ahead of a constraint, the lower bound
    keeps the scoop tip from passing it.

    The object centre projects to ``d_origin_x + d`` on the scoop axis (``scoop_center_x + d``
    for the default hand), so the tip is ``scoop_length − d_origin_x − d`` beyond it; the tip must
    stop at the constraint ``room`` ahead of the centre along the approach (the paper sets d's
    bounds from the hand's dimensions for Experiment 2). ``hand`` default ``HandParams()``,
    ``d_max`` default ``D_MAX``: today's bounds, bit for bit.
    """
    d_max = D_MAX if d_max is None else float(d_max)
    if room is None:
        return (0.0, d_max)
    if hand is None:  # today's expression (the default hand: scoop_length − d_origin_x = scoop_center_x)
        reach = float(scoopjax.HandParams().scoop_center_x)
    else:
        reach = float(hand.scoop_length) - float(hand.d_origin_x)
    lo = min(max(0.0, reach - room), d_max - 0.01)
    return (lo, d_max)


def _d_range(cloud, approach, limit_point_along, hand=None, d_max=None):
    """d bounds that keep the scoop tip from passing the constraint ahead of the object (``d_bounds``)."""
    return d_bounds(_room(cloud, approach, limit_point_along), hand, d_max)


D_MAX = 0.08
"""The default upper bound of d (m); the simulator validates plans against it."""
GAMMA_CONSTRAINED = (-math.radians(30.0), math.radians(30.0))
"""γ range when the slide must head into a second constraint (wall, box wall)."""


def setup_table(key, name: str, pose: str, yaw: float, hand=None, d_max=None) -> Setup:
    """Experiment 1: on the open table, slide on the table from any direction.

    ``hand`` and ``d_max`` (defaults: today's hand and ``D_MAX``) set the d bounds (``d_bounds``).
    """
    spec = scene.table_scene(name, pose=pose_matrix(name, pose), yaw=yaw)
    cloud = _cloud(key, spec)
    lo, hi = _bounds() if d_max is None else _bounds(d=d_bounds(None, hand, d_max))
    pr = Problem(cloud, np.array([0.0, 0.0, 1.0]), 0.0, np.array([1.0, 0.0, 0.0]), lo, hi, np.zeros((0, 4)))
    ss = _sim_scene(spec, [0, 0, 1], [0, 0, 0], (), name)
    return Setup(pr, ss, _height(spec), {"scene": "table"})


def setup_wall(key, name: str, pose: str, yaw: float, slide: str, hand=None, d_max=None) -> Setup:
    """Experiment 2: against the wall y = WALL_Y; ``slide`` = "wall" (scoop down the wall toward
    the table) or "table" (scoop on the table toward the wall). ``hand``, ``d_max``: the d bounds'
    hand and upper bound (``d_bounds``; defaults today's)."""
    spec = scene.wall_scene(name, pose=pose_matrix(name, pose), yaw=yaw)
    cloud = _cloud(key, spec)
    wy = scene.WALL_Y
    wall_box = (np.array([0.0, wy + 0.02, 0.28]), np.array([0.6, 0.02, 0.32]))
    if slide == "wall":
        n, ref = np.array([0.0, -1.0, 0.0]), np.array([0.0, 0.0, -1.0])
        room = _room(cloud, ref, 0.0)  # the table z = 0 is ahead of the tip (along −z)
        d = d_bounds(room, hand, d_max)
        obst = np.array([[0.0, 0.0, 1.0, 0.0]])  # fingers stay above the table
        pr = Problem(cloud, n, float(n @ [0, wy, 0]), ref, *_bounds(d=d, gamma=GAMMA_CONSTRAINED), obst)
        ss = _sim_scene(spec, n, [0.0, wy, 0.0], (TABLE_BOX,), name)
    elif slide == "table":
        n, ref = np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0])
        room = _room(cloud, ref, wy)
        d = d_bounds(room, hand, d_max)
        obst = np.array([[0.0, -1.0, 0.0, -wy]])  # fingers stay in front of the wall
        pr = Problem(cloud, n, 0.0, ref, *_bounds(d=d, gamma=GAMMA_CONSTRAINED), obst)
        ss = _sim_scene(spec, n, [0.0, 0.0, 0.0], (wall_box,), name)
    else:
        raise ValueError(f"slide must be 'wall' or 'table', got {slide!r}")
    return Setup(pr, ss, _height(spec), {"scene": f"wall/{slide}", "d_bounds_mm": [1e3 * v for v in d]}, room)


def setup_object(key, name: str, pose: str, yaw: float, hand=None, d_max=None) -> Setup:
    """Experiment 3a: against the cracker box's −y face; slide down that face (like the wall).
    ``hand``, ``d_max``: as in :func:`setup_wall`."""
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
    pr = Problem(cloud, n, float(n @ [0, fy, 0]), ref, *_bounds(d=d, gamma=GAMMA_CONSTRAINED), obst)
    ss = _sim_scene(spec, n, [0.0, fy, 0.0], (TABLE_BOX, cbox), name)
    return Setup(pr, ss, _height(spec), {"scene": "cracker_box_face", "d_bounds_mm": [1e3 * v for v in d]}, room)


BOX_CLEARANCE = 0.087
"""Inner length (m) of the Exp. 3 box along the slide beyond the object and the scoop: start gap
15 + palm 20 + the palm's corners at γ = 30° 30 + 22 mm spare (the 0.40 m box of ``scene`` is a
153 mm object + a 160 mm scoop + this)."""


def box_inner_length(object_extent: float, scoop_length: float) -> float:
    """Inner length (m) along the slide of an open box that holds the object and the hand:
    ``scene.OPEN_BOX_INNER``'s 0.40 m, or longer where object + scoop + ``BOX_CLEARANCE`` need it."""
    return max(float(scene.OPEN_BOX_INNER[1]), float(object_extent) + float(scoop_length) + BOX_CLEARANCE)


def _target_extent(spec, axis) -> float:
    body = [b for b in spec.bodies if b.label == scene.Label.TARGET][0]
    v = np.concatenate([np.asarray(p.vertices) for p in body.parts]) @ np.asarray(axis, float)
    return float(v.max() - v.min())


def setup_box(key, name: str, pose: str, yaw: float, hand=None, d_max=None, fit_scoop_length=None) -> Setup:
    """Experiment 3b: inside the open box against its far wall; slide on the floor toward it.

    ``hand``, ``d_max``: as in :func:`setup_wall`. ``fit_scoop_length`` (m): size the box so that
    a hand with a scoop this long fits behind the object (:func:`box_inner_length`; the box stays
    centred on the origin, so the object, against the far wall, moves with it); None keeps
    ``scene.OPEN_BOX_INNER`` (today's box, bit for bit). A design study passes its longest scoop,
    so that every design meets the same box.
    """
    inner = tuple(scene.OPEN_BOX_INNER)
    spec = scene.box_scene(name, pose=pose_matrix(name, pose), yaw=yaw)
    if fit_scoop_length is not None:
        ly = box_inner_length(_target_extent(spec, [0.0, 1.0, 0.0]), fit_scoop_length)
        if ly > inner[1]:
            # scene.box_scene reads the module's OPEN_BOX_INNER when called: build it with the
            # longer box (scene.box_scene has no size argument; see the report of issue 17).
            inner = (inner[0], ly, inner[2])
            saved = scene.OPEN_BOX_INNER
            try:
                scene.OPEN_BOX_INNER = inner
                spec = scene.box_scene(name, pose=pose_matrix(name, pose), yaw=yaw)
            finally:
                scene.OPEN_BOX_INNER = saved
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
    pr = Problem(cloud, n, float(w), ref, *_bounds(d=d, gamma=GAMMA_CONSTRAINED), obst)
    ss = _sim_scene(spec, n, [0.0, 0.0, w], walls, name)
    info = {"scene": "open_box", "d_bounds_mm": [1e3 * v for v in d]}
    if fit_scoop_length is not None:
        info["box_inner_mm"] = [1e3 * v for v in inner]
    return Setup(pr, ss, _height(spec), info, room)


SETUPS = {"table": setup_table, "wall": setup_wall, "object": setup_object, "box": setup_box}


# ----------------------------------------------------------------------------------------------
# Trials: plan, simulate, record
# ----------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class TrialSpec:
    """One trial: an id, the setup to build and its arguments, the objective and a seed."""

    id: str
    group: str
    name: str
    pose: str
    yaw: float
    setup: str
    objective: str = "fo2"
    seed: int = 0
    """Seeds the planner's key (and the view cloud unless ``cloud_seed`` is set)."""
    setup_kw: tuple = ()
    cloud_seed: int | None = None
    """Seeds the view cloud (Table I keeps one cloud per object across runs)."""


def run_trials(specs: Sequence[TrialSpec], store: Trials, *, config, search, batch: int, simulate: bool = True,
               desc: str = "trials", sim_threads: int | None = None, hand=None, d_max: float | None = None,
               success=None, jitter_seed: int | None = None, plans_from: "Trials | None" = None) -> None:
    """Run every spec not yet in ``store``; each record is appended as soon as its batch is done.

    ``hand`` (default ``HandParams()``) is planned with and simulated (the MJCF is built from the
    same object); ``d_max`` (default ``D_MAX``) is the upper d bound, and the constrained scenes'
    lower d bound follows from ``hand`` (``d_bounds``). Both None: today's trials, bit for bit.
    ``success`` (a ``sim.SuccessConfig``; default: the disturbance phase runs) sets the rules;
    ``jitter_seed`` perturbs every object's start pose by ``JITTER`` (label noise), one key per trial.
    ``plans_from``: an earlier run's records; a batch whose trials are all there (with their pre-grasp
    pose) is executed on those plans instead of planning again (the planner is deterministic given
    the seeds, so this only saves its time).
    """
    from scoopjax.sim.success import SuccessConfig

    success = SuccessConfig(disturbance=True) if success is None else success
    hand_kw = {k: v for k, v in (("hand", hand), ("d_max", d_max)) if v is not None}
    todo = [s for s in specs if not store.done(s.id)]
    if not todo:
        return
    with progress() as prog:
        task = prog.add_task(f"{desc} ({len(specs) - len(todo)} already done)", total=len(todo))
        for objective in sorted({s.objective for s in todo}):
            group = [s for s in todo if s.objective == objective]
            for b0 in range(0, len(group), batch):
                chunk = group[b0:b0 + batch]
                setups = []
                for s in chunk:
                    ck = jax.random.key(s.seed if s.cloud_seed is None else s.cloud_seed)
                    setups.append(SETUPS[s.setup](jax.random.fold_in(ck, 1), s.name, s.pose, s.yaw, **dict(s.setup_kw),
                                                  **hand_kw))
                t0 = time.perf_counter()
                keys = [jax.random.fold_in(jax.random.key(s.seed), 2) for s in chunk]
                reuse = [_plan_of_record(plans_from.records.get(s.id)) if plans_from is not None else None for s in chunk]
                reused = all(p is not None for p in reuse)
                if reused:  # the same trials' plans from an earlier run (label noise)
                    plans, redo = reuse, []
                else:
                    plans = plan_many(keys, [st.problem for st in setups],
                                      objective=objective, config=config, search=search, batch=batch, hand=hand)
                    # One re-plan for a plan whose own model found no grasp (see replan_problem).
                    redo = [i for i, p in enumerate(plans) if not grasp_found(p)]
                if redo:
                    keys2 = [jax.random.fold_in(jax.random.key(chunk[i].seed), 3) for i in redo]
                    again = plan_many(keys2, [replan_problem(setups[i].problem) for i in redo],
                                      objective=objective, config=config, search=search, batch=batch, hand=hand)
                    for i, p in zip(redo, again):
                        p["replanned"] = True
                        p["first_no_grasp_reason"] = plans[i].get("no_grasp_reason", "")
                        plans[i] = p
                plan_s = time.perf_counter() - t0
                sims: list[Any] = [None] * len(chunk)
                sim_s = 0.0
                run = [i for i, p in enumerate(plans) if grasp_found(p)]  # no plan executed that cannot grasp
                if simulate and run:
                    t0 = time.perf_counter()
                    res = _simulate_trials([plans[i] for i in run], [setups[i].sim_scene for i in run],
                                           [chunk[i] for i in run], sim_threads, hand, success, jitter_seed)
                    sim_s = time.perf_counter() - t0
                    for i, r in zip(run, res):
                        sims[i] = r
                for s, st, p, r in zip(chunk, setups, plans, sims):
                    rec = {
                        "id": s.id, "group": s.group, "object": s.name, "pose": s.pose, "yaw_deg": math.degrees(s.yaw),
                        "objective": objective, "seed": s.seed, "cloud_seed": s.cloud_seed, **st.info,
                        "height_mm": 1e3 * st.height_m, "weight_g": 1e3 * objects.load(s.name).mass_kg,
                        **{k: p[k] for k in ("theta_r_deg", "theta_l_deg", "d_mm", "gamma_deg", "alpha_deg",
                                             "fitness", "gii", "area_ratio", "feasible", "generations", "x")},
                        "contact_kinds": p["contact_kinds"], "grasp_found": grasp_found(p),
                        "T_world_hand": np.asarray(p["T_world_hand"], float).tolist(),
                        "plane_normal": np.asarray(p["plane_normal"], float).tolist(),
                        "plans_from": str(plans_from.path) if reused else None,
                        "no_grasp_reason": p.get("no_grasp_reason", ""), "replanned": bool(p.get("replanned", False)),
                        "plan_batch_s": plan_s, "plan_s_per_trial": plan_s / len(chunk),
                    }
                    if simulate and r is None:  # the planner found no grasp, even after the re-plan
                        rec.update({"success": False, "failure": "planner",
                                    "reason": f"planner found no grasp: {p.get('no_grasp_reason', '') or 'no finger contact'}",
                                    "sim_s_per_trial": 0.0})
                    elif r is not None:
                        rec.update(sim_record(r))
                        rec["sim_s_per_trial"] = sim_s / max(len(run), 1)
                    store.append(rec)
                prog.advance(task, len(chunk))


JITTER = (0.0005, math.radians(0.5))
"""Start-pose jitter of the label-noise runs (``--jitter-seed``): 0.5 mm in the plane, 0.5° of yaw (std)."""


def _simulate_trials(plans, scenes, specs, nthread, hand, success, jitter_seed):
    """``simulate_batch``; with ``jitter_seed`` each trial's start pose is jittered by its own key
    (seeded by the jitter seed and the trial's seed, so a resumed run draws the same)."""
    if jitter_seed is None:
        return simulate_batch(plans, scenes, backend="mujoco", nthread=nthread, hand=hand, success=success)
    out = []
    for p, sc, s in zip(plans, scenes, specs):
        key = jax.random.fold_in(jax.random.key(int(jitter_seed)), int(s.seed))
        out += simulate_batch([p], [sc], backend="mujoco", nthread=nthread, hand=hand, success=success, key=key,
                              pose_noise=JITTER)
    return out


_PLAN_FIELDS = ("theta_r_deg", "theta_l_deg", "d_mm", "gamma_deg", "alpha_deg", "fitness", "gii", "area_ratio",
                "feasible", "generations", "x", "contact_kinds", "T_world_hand", "plane_normal", "no_grasp_reason")


def _plan_of_record(rec: dict | None) -> dict | None:
    """The plan dict of an earlier trial record (None if it lacks the pre-grasp pose)."""
    if rec is None or "T_world_hand" not in rec:
        return None
    p = {k: rec[k] for k in _PLAN_FIELDS if k in rec}
    p["grasp_found"] = bool(rec["grasp_found"])
    p["replanned"] = bool(rec.get("replanned", False))
    p["plan_s"] = 0.0
    return p


def grasp_found(plan: dict) -> bool:
    """The plan's model found a grasp (``Plan.grasp_found``: feasible, fitness > 0, a finger contact)."""
    if "grasp_found" in plan:
        return bool(plan["grasp_found"])
    fingers = [k for k in plan.get("contact_kinds", []) if k.startswith("finger")]
    return bool(plan["feasible"]) and float(plan["fitness"]) > 0 and bool(fingers)


def replan_problem(pr: Problem) -> Problem:
    """The problem of the one re-plan: d bounded by the fingers, not by where the scoop tip stops.

    The first plan's lower d bound keeps the scoop tip from passing the constraint ahead of the
    object (``_d_range``); on walls that forces d ≈ 65–80 mm, where the fingers no longer reach
    the object. The paper bounds d by the fingers, so the re-plan lets d go down to 0: the
    closed-loop slide then simply stops where the tip meets the constraint (the measured d stops
    decreasing), and the obstacle planes still keep the fingers out of the constraint.
    """
    lo = np.asarray(pr.lower, float).copy()
    lo[2] = 0.0
    return dataclasses.replace(pr, lower=lo)


def _finite_or_none(v: float) -> float | None:
    """``v`` as a float, or None (JSON null) where it is NaN or infinite (e.g. the slip of a rollout
    stopped early: it never reached the transport)."""
    v = float(v)
    return v if math.isfinite(v) else None


def sim_record(r) -> dict:
    """The fields of a trial record that come from its ``SimResult`` (mm, N; null where undefined)."""
    mm = lambda v: _finite_or_none(1e3 * v)
    return {"success": bool(r.success), "with_finger": bool(r.with_finger),
            "disturbance": None if r.disturbance is None else bool(r.disturbance),
            "disturbance_mm": mm(r.disturbance_translation),
            "disturbance_deg": _finite_or_none(math.degrees(r.disturbance_rotation)),
            "held_at_end": bool(r.held_at_end), "failure": r.failure, "reason": r.reason, "lift_mm": mm(r.lift),
            "slip_mm": mm(r.slip), "finger_at_lift": bool(r.finger_at_lift), "push_mm": mm(r.push),
            "slide_reached": bool(r.slide_reached), "d_error_mm": mm(r.d_error),
            "peak_finger_force_n": _finite_or_none(r.peak_finger_force),
            "peak_scoop_force_n": _finite_or_none(r.peak_scoop_force),
            "start_collisions": list(r.start_collisions), "events": [[e.name, e.time] for e in r.contact_events]}


FAILURE_KINDS = ("planner", "pushed_off", "thrown", "dropped", "not_lifted", "diverged")
"""The failure taxonomy of the result tables under the paper's rule (``SimResult.failure`` plus
``planner``); ``dropped`` = picked up, then lost before the end of the hold."""
RULES = ("paper", "with_finger", "disturbance")
"""The success rules reported side by side (``scoopjax.sim.success``)."""


def rule_ok(rec: dict, rule: str) -> bool:
    """A record's outcome under ``rule`` (a planner failure, or a rule not measured, is False)."""
    return bool(rec.get("success" if rule == "paper" else rule))


def rule_counts(recs: Sequence[dict]) -> dict:
    """``{"paper": "k/n", "with_finger": "k/n", "disturbance": "k/n" or "not run"}`` of records."""
    out = {}
    for rule in RULES:
        if rule == "disturbance" and not any(r.get("disturbance") is not None for r in recs):
            out[rule] = "not run"
        else:
            out[rule] = f"{sum(rule_ok(r, rule) for r in recs)}/{len(recs)}"
    return out


def failure_kind(rec: dict) -> str:
    """A record's failure kind ("" on success); records of older runs map from their reason."""
    if rec.get("success"):
        return ""
    if "failure" in rec:
        return rec["failure"]
    return "not_lifted" if "lifted" in rec.get("reason", "") or "touched" in rec.get("reason", "") else "dropped"


def add_common_args(ap) -> None:
    ap.add_argument("--quick", action="store_true", help="tiny counts and model for a few-minute check")
    ap.add_argument("--out", default=str(RESULTS), help="output directory (default benchmarks/results)")
    ap.add_argument("--n-points", type=int, default=None, help="planner points (default 1024; quick 128)")
    ap.add_argument("--population", type=int, default=None, help="GA population (default 50; quick 12)")
    ap.add_argument("--batch", type=int, default=None, help="problems per compiled call (default 10; quick 2)")
    ap.add_argument("--min-generations", type=int, default=None,
                    help="GA generations always run before the stall test (default 3, the library's; quick 1)")
    ap.add_argument("--no-disturbance", action="store_true",
                    help="skip the disturbance phase (the disturbance rule then reads 'not run')")
    ap.add_argument("--jitter-seed", type=int, default=None,
                    help="label noise: jitter every object's start pose by 0.5 mm / 0.5 deg with this seed "
                         "(write to another --out)")
    ap.add_argument("--plans-from", default=None, metavar="DIR",
                    help="execute the plans recorded in DIR/<name>.jsonl instead of planning again (with --jitter-seed)")


def configs(args) -> tuple[Any, Any, int]:
    n = args.n_points or (128 if args.quick else 1024)
    pop = args.population or (12 if args.quick else 50)
    batch = args.batch or (2 if args.quick else 10)
    cfg = scoopjax.ModelConfig(n_points=n)
    ming = args.min_generations or (1 if args.quick else 3)
    srch = scoopjax.SearchConfig(population_size=pop, max_generations=max(ming, 3 if args.quick else 10),
                                 min_generations=ming, stall_window=1 if args.quick else 3)
    return cfg, srch, batch


def success_config(args):
    """The ``sim.SuccessConfig`` of a script's arguments (the disturbance phase unless ``--no-disturbance``)."""
    from scoopjax.sim.success import SuccessConfig

    return SuccessConfig(disturbance=not getattr(args, "no_disturbance", False))


def config_dict(cfg, srch, batch) -> dict:
    return {"model_config": dataclasses.asdict(cfg), "search_config": dataclasses.asdict(srch), "batch": batch,
            "view_points": VIEW_POINTS, "depth_noise": dataclasses.asdict(scene.DepthNoise()),
            "sim_backend": "mujoco (C, mujoco.rollout in control chunks, closed loop)",
            "sim_model": dataclasses.asdict(__import__("scoopjax.sim", fromlist=["PhysicsConfig"]).PhysicsConfig()),
            "hand": {f.name: float(getattr(scoopjax.HandParams(), f.name)) for f in dataclasses.fields(scoopjax.HandParams())},
            "sim_controller": dataclasses.asdict(__import__("scoopjax.sim", fromlist=["ControllerConfig"]).ControllerConfig())}


def taxonomy(recs: Sequence[dict]) -> dict:
    """Counts of successes and of each failure kind, plus the slide and force statistics (mm, × weight)."""
    kinds = {k: 0 for k in FAILURE_KINDS}
    for r in recs:
        k = failure_kind(r)
        if k:
            kinds[k] = kinds.get(k, 0) + 1
    sim = [r for r in recs if "push_mm" in r]
    push = [r["push_mm"] for r in sim if r["push_mm"] is not None and r["push_mm"] == r["push_mm"]]
    ff = [r["peak_finger_force_n"] / (9.81e-3 * r["weight_g"]) for r in sim if (r.get("peak_finger_force_n") or 0) > 0]
    fs = [r["peak_scoop_force_n"] / (9.81e-3 * r["weight_g"]) for r in sim if (r.get("peak_scoop_force_n") or 0) > 0]
    med = lambda v: float(np.median(v)) if v else float("nan")
    return {"trials": len(recs), "success": sum(bool(r.get("success")) for r in recs), "rules": rule_counts(recs),
            "failures": kinds,
            "start_collisions": sum(bool(r.get("start_collisions")) for r in sim), "simulated": len(sim),
            "replanned": sum(bool(r.get("replanned")) for r in recs),
            "median_push_mm": med(push), "median_peak_finger_per_weight": med(ff), "median_peak_scoop_per_weight": med(fs)}


def taxonomy_markdown(rows: Sequence[tuple[str, Sequence[dict]]]) -> list[str]:
    """Markdown table: one row per (label, records) with successes and the failure taxonomy."""
    L = ["| condition | paper rule | with finger | disturbance | planner (no grasp) | pushed off | thrown | dropped | not lifted "
         "| start collisions | re-planned | median push (mm) | median peak finger / weight | median peak scoop / weight |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for label, recs in rows:
        t = taxonomy(recs)
        f = t["failures"]
        n = t["trials"]
        rc = t["rules"]
        L.append(f"| {label} | **{t['success']}/{n}** | {rc['with_finger']} | {rc['disturbance']} | {f['planner']} | "
                 f"{f['pushed_off']} | {f['thrown']} | {f['dropped']} | "
                 f"{f['not_lifted'] + f['diverged']} | {t['start_collisions']}/{t['simulated']} | "
                 f"{t['replanned']} | {t['median_push_mm']:.1f} | {t['median_peak_finger_per_weight']:.1f} | "
                 f"{t['median_peak_scoop_per_weight']:.1f} |")
    return L
