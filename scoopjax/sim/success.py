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

Everything here is host NumPy (SI units); ``scoopjax.sim.rollout`` measures, this module judges.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

RULES = ("paper", "with_finger", "disturbance")
"""The success rules, in the order they are reported."""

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


def rotation_angle(q0: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Angles (rad) of the rotations from unit quaternion ``q0`` (4,) to each of ``q`` (..., 4) (w, x, y, z).

    Example:
      >>> q90 = np.array([math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)])
      >>> round(float(np.degrees(rotation_angle(np.array([1.0, 0, 0, 0]), q90))), 6)
      90.0
    """
    dot = np.abs(np.asarray(q, float) @ np.asarray(q0, float))
    return 2.0 * np.arccos(np.clip(dot, 0.0, 1.0))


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
