"""The success rules of a simulated scoop grasp and their thresholds: the one home of both.

Three rules are reported side by side (``SimResult.success`` is the first):

* ``paper`` — the paper's own rule (Turco et al., Sec. III: "a grasp was considered successful
  if the object was picked up and moved to the final position without falling"): at the end of
  the lift the object centre is at least ``SuccessConfig.pickup_height`` above where it started
  (world +z), it stays that high through the transport and the hold (never dropped), and it
  still touches the hand at the end.
  How far the object moved inside the hand is measured (``SimResult.slip``) but not judged: an
  object pushed toward the palm while it is caged is what the paper describes.
* ``with_finger`` — ``paper`` and at least one finger on the object at the end of the lift (an
  object lifted by the scoop alone counts for ``paper`` but not here).
* ``disturbance`` — opt-in (``SuccessConfig.disturbance``): after the hold, a force equal to the
  object's weight is applied at its centre of mass along −x, +x, −y, +y, −z, +z of the world in
  turn, ``disturbance_duration`` each, with the hand held still; success if the object never
  moves more than ``disturbance_translation`` nor turns more than ``disturbance_rotation`` from
  where it was held when the disturbance started. This is DexGraspBench's external-force test
  (BODex, ICRA 2025): six world directions, the object's mass × 10 m/s², 5 cm and 15°; there each
  direction starts again from the grasp and lasts 500 steps, here they follow one another from
  the one executed grasp (a real grasp cannot be reset) and last 0.5 s each. ``paper`` must hold
  first: a grasp that failed it fails this too.

A failed rollout is also given one failure kind (``failure``; ``SimResult.failure``), from the
same measurements: these labels explain a failure and never change which rollouts succeed.

Everything here is host NumPy (SI units); ``scoopjax.sim.scoring`` measures, this module judges.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from scoopjax.spatial import rotation_angle

RULES = ("paper", "with_finger", "disturbance")
"""The success rules, in the order they are reported."""

FAILURES = ("diverged", "thrown", "pushed_off", "not_lifted", "dropped")
"""Failure kinds of ``SimResult.failure`` under the paper's rule ("" on success), see ``failure``:
``dropped`` = picked up, then lost before the end of the hold."""

THROWN_RISE = 0.01
"""Rise of the object centre (m) above which an object that touched nothing (no support, no hand
geom) for a whole ``SuccessConfig.hold_window`` before the lift counts as thrown: 1 cm, well above
the millimetres of contact penetration and bouncing on the table, a fifth of the pickup height."""

PUSH_LIMIT = 0.02
"""In-plane push of the object during the slide, or measured D − D* at its end (m), above which a
slide that did not reach d* counts as having pushed the object off: 2 cm, beyond the few
millimetres an object shifts as the scoop's edge passes under it."""

DISTURBANCE_DIRECTIONS = np.array([[-1.0, 0, 0], [1, 0, 0], [0, -1, 0], [0, 1, 0], [0, 0, -1], [0, 0, 1]])
"""(6, 3) world directions of the disturbance force, in the order applied (DexGraspBench's)."""


@dataclasses.dataclass(frozen=True)
class SuccessConfig:
    """Thresholds of the success rules, and whether the disturbance test runs (SI units).

    Example:
      >>> SuccessConfig().pickup_height, SuccessConfig().disturbance
      (0.05, False)
    """

    pickup_height: float = 0.05
    """Rise of the object centre against gravity that counts as picked up (m): 5 cm, half the
    10 cm lift, so an object dragged or tipped on the table never passes."""
    hold_window: float = 0.02
    """Window at the end of the rollout (and at the end of the lift, for ``with_finger``) in which
    a hand contact counts as holding (s): one control period."""
    disturbance: bool = False
    """Run the disturbance phase after the hold (it adds 6 × ``disturbance_duration`` of simulated
    time per rollout, so the default rollout does not pay for it)."""
    disturbance_duration: float = 0.5
    """How long each of the six forces is applied (s)."""
    disturbance_translation: float = 0.05
    """Largest displacement of the object centre during the disturbance (m)."""
    disturbance_rotation: float = math.radians(15.0)
    """Largest rotation of the object during the disturbance (rad)."""

    def __post_init__(self):
        for name in ("pickup_height", "hold_window", "disturbance_duration", "disturbance_translation",
                     "disturbance_rotation"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"SuccessConfig.{name} must be positive and finite, got {v}")

    @property
    def disturbance_total(self) -> float:
        """Simulated time of the whole disturbance phase (s); 0 when it does not run.

        Example:
          >>> SuccessConfig(disturbance=True).disturbance_total
          3.0
        """
        return len(DISTURBANCE_DIRECTIONS) * self.disturbance_duration if self.disturbance else 0.0


def paper(rise_at_lift_end: float, lowest_rise_after_lift: float, completed: bool, held_at_end: bool,
          cfg: SuccessConfig) -> bool:
    """The paper's rule: picked up, still held at the final position, never dropped.

    Args:
      rise_at_lift_end: rise of the object centre (world +z) at the end of the lift (m).
      lowest_rise_after_lift: the lowest rise from the end of the lift to the end of the hold (m):
        an object that fell during the transport goes below ``cfg.pickup_height``.
      completed: the rollout ran through the transport and the hold.
      held_at_end: a hand geom (scoop, palm, finger) touched the object in the last
        ``cfg.hold_window`` (an object left lying on a wall top is not held).
      cfg: the thresholds.

    Returns:
      Whether the grasp succeeded by the paper's rule (False for any non-finite rise).

    Example:
      >>> cfg = SuccessConfig()
      >>> paper(0.10, 0.09, True, True, cfg), paper(0.10, 0.0, True, True, cfg), paper(0.10, 0.09, True, False, cfg)
      (True, False, False)
    """
    ok = math.isfinite(rise_at_lift_end) and math.isfinite(lowest_rise_after_lift)
    return bool(ok and completed and rise_at_lift_end >= cfg.pickup_height
                and lowest_rise_after_lift >= cfg.pickup_height and held_at_end)


def with_finger(paper_ok: bool, finger_at_lift: bool) -> bool:
    """``paper`` and a finger on the object at the end of the lift.

    Example:
      >>> with_finger(True, False), with_finger(True, True)
      (False, True)
    """
    return bool(paper_ok and finger_at_lift)


def thrown(free: np.ndarray, rise: float, window: int) -> bool:
    """The object was airborne before the lift: free of every contact for ``window`` samples in a row,
    after rising more than :data:`THROWN_RISE`.

    Args:
      free: (T,) per sample before the lift, the object touches nothing (every support surface is sensed).
      rise: the largest rise of the object centre before the lift (m).
      window: samples in a row (``SuccessConfig.hold_window`` in steps).

    Example:
      >>> thrown(np.array([False] + [True] * 10), 0.03, 10), thrown(np.array([True] * 10), 0.005, 10)
      (True, False)
    """
    run = np.convolve(free.astype(int), np.ones(window, int), mode="valid") >= window if free.size >= window else np.zeros(0, bool)
    return bool(run.any()) and rise > THROWN_RISE


def pushed_off(slide_reached: bool, push: float, d_error: float) -> bool:
    """The slide ended short of d* after pushing the object more than :data:`PUSH_LIMIT`.

    Args:
      slide_reached: the measured d reached d* (``SimResult.slide_reached``).
      push: in-plane displacement of the object centre during the slide (m); NaN when unknown.
      d_error: measured D − planned D* at the end of the slide (m).

    Example:
      >>> pushed_off(False, 0.03, 0.0), pushed_off(True, 0.03, 0.0), pushed_off(False, float("nan"), 0.05)
      (True, False, False)
    """
    return bool(not slide_reached and np.isfinite(push) and (push > PUSH_LIMIT or d_error > PUSH_LIMIT))


def failure(*, finite: bool, paper_ok: bool, rise_at_lift_end: float, lowest_rise_after_lift: float,
            was_thrown: bool, rise_before_lift: float, was_pushed_off: bool, push: float, scoop_touched: bool,
            cfg: SuccessConfig) -> tuple[str, str]:
    """The failure kind (one of :data:`FAILURES`, "" on success) and its one-line reason.

    In this order: a non-finite state is ``diverged``; a rollout that passed ``paper`` has none; one
    picked up at the end of the lift was ``dropped``; then ``thrown`` (:func:`thrown`),
    ``pushed_off`` (:func:`pushed_off`), else ``not_lifted``.

    Args:
      finite: the whole recorded state is finite.
      paper_ok: ``paper``'s verdict.
      rise_at_lift_end, lowest_rise_after_lift: as for ``paper`` (m).
      was_thrown: :func:`thrown`'s verdict; rise_before_lift: its ``rise`` (m).
      was_pushed_off: :func:`pushed_off`'s verdict; push: its ``push`` (m).
      scoop_touched: the scoop touched the object at some time.
      cfg: the thresholds.

    Example:
      >>> kw = dict(finite=True, paper_ok=False, lowest_rise_after_lift=0.0, was_thrown=False, rise_before_lift=0.0,
      ...           was_pushed_off=False, push=0.0, scoop_touched=True, cfg=SuccessConfig())
      >>> failure(rise_at_lift_end=0.08, **kw)
      ('dropped', 'the object fell during the transport or hold: its rise went down to 0.0 cm < 5.0 cm')
      >>> failure(rise_at_lift_end=0.01, **kw)[0]
      'not_lifted'
    """
    if not finite:
        return "diverged", "simulation diverged (non-finite state)"
    if paper_ok:
        return "", ""
    if rise_at_lift_end >= cfg.pickup_height:
        return "dropped", (f"the object fell during the transport or hold: its rise went down to {100 * lowest_rise_after_lift:.1f} cm "
                           f"< {100 * cfg.pickup_height:.1f} cm" if lowest_rise_after_lift < cfg.pickup_height else
                           "the object was not held at the end: no hand contact in the last control period")
    if was_thrown:
        return "thrown", (f"the object left the hand before the lift (thrown, or rolled off the scoop): free for "
                          f"≥ 20 ms after rising {100 * rise_before_lift:.1f} cm")
    if was_pushed_off:
        return "pushed_off", f"the scoop pushed the object: moved {100 * push:.1f} cm during the slide, d* not reached"
    why = "the scoop never touched the object" if not scoop_touched else "the object was not lifted with the hand"
    return "not_lifted", f"{why}: object rose {100 * rise_at_lift_end:.1f} cm < {100 * cfg.pickup_height:.1f} cm"


def disturbance_motion(pos: np.ndarray, quat: np.ndarray) -> tuple[float, float]:
    """Largest displacement (m) and rotation (rad) of the object from its first sample.

    Args:
      pos: (T, 3) object centre positions during the disturbance, the first where it was held (m).
      quat: (T, 4) object orientations (w, x, y, z), same samples.

    Returns:
      ``(translation, rotation)``; NaN for no samples or a non-finite state.

    Example:
      >>> p = np.array([[0.0, 0, 0], [0.01, 0, 0], [0.0, 0.02, 0]])
      >>> q = np.tile([1.0, 0, 0, 0], (3, 1))
      >>> tuple(round(v, 6) for v in disturbance_motion(p, q))
      (0.02, 0.0)
    """
    pos, quat = np.asarray(pos, float), np.asarray(quat, float)
    if len(pos) == 0 or not (np.isfinite(pos).all() and np.isfinite(quat).all()):
        return float("nan"), float("nan")
    tr = float(np.linalg.norm(pos - pos[0], axis=1).max())
    rot = float(rotation_angle(quat[0], quat).max())
    return tr, rot


def disturbance(paper_ok: bool, translation: float, rotation: float, cfg: SuccessConfig) -> bool:
    """The disturbance rule: ``paper`` and the object moved < 5 cm and < 15° under the six forces.

    Example:
      >>> disturbance(True, 0.01, 0.1, SuccessConfig()), disturbance(True, 0.06, 0.1, SuccessConfig())
      (True, False)
    """
    ok = math.isfinite(translation) and math.isfinite(rotation)
    return bool(paper_ok and ok and translation < cfg.disturbance_translation and rotation < cfg.disturbance_rotation)


def count(results, rule: str) -> str:
    """``"k/n"`` of a list of ``SimResult`` (or records with the rule's field) under ``rule``.

    The disturbance rule reads ``"not run"`` when no result ran it.

    Example:
      >>> import types
      >>> rs = [types.SimpleNamespace(success=True, with_finger=False, disturbance=None)] * 2
      >>> count(rs, "paper"), count(rs, "with_finger"), count(rs, "disturbance")
      ('2/2', '0/2', 'not run')
    """
    if rule not in RULES:
        raise ValueError(f"rule must be one of {RULES}, got {rule!r}")
    get = (lambda r, k: r.get(k)) if results and isinstance(results[0], dict) else (lambda r, k: getattr(r, k, None))
    field = "success" if rule == "paper" else rule
    vals = [get(r, field) for r in results]
    if rule == "disturbance" and all(v is None for v in vals):
        return "not run"
    return f"{sum(bool(v) for v in vals)}/{len(vals)}"
