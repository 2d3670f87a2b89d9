"""MJCF of the Soft ScoopGripper generated from ``HandParams``, and of scenes around it.

The model (one body tree, everything inside MJX's supported subset):

* ``palm`` — the upper hand U. Its body frame *is* U; it carries the 6-DoF wrist that stands in
  for the arm: three slides (``wrist_x``, ``wrist_y``, ``wrist_z``, along the arm-base frame's
  axes, the arm-base frame being the sliding-plane frame P of the scene) and three hinges applied
  in sequence (``wrist_yaw`` about the plane normal, ``wrist_pitch`` about the hand's y axis =
  the scoop hinge line, ``wrist_roll`` about the hand's x). The body origin is H's origin (on the
  scoop hinge line at the scoop's top surface), so pitching never moves the scoop hinge. The
  palm box is x ∈ [−palm_depth, 0], |y| ≤ palm_half_width, z ∈ [0, palm_height] in U;
  ``PhysicsConfig.palm_bevel`` steps its back-bottom edge (``palm_boxes``) so that it clears the
  plane for α down to −20°. A site
  ``wrist_ft`` on the palm's back face carries the wrist force/torque sensor (the paper's ATI).
* ``scoop`` — child of the palm on the hinge ``scoop_hinge`` (axis −y of U, so a positive angle
  β closes the scoop toward the fingers). Its body frame is H when ``β = wrist_pitch`` (then
  ``R_UH = rot_y(−β)`` undoes the pitch and the scoop lies flat). Plate box
  x ∈ [0, L − wedge], z ∈ [−thickness, 0], plus a 6-vertex knife-edge wedge mesh over the last
  ``scoop_wedge_length`` whose top slopes from z = 0 down to the bottom face at the tip.
* ``finger_r`` / ``finger_l`` — dovetail hinges at (0, ∓finger_base_y, finger_base_z) of U, axis
  −x, position servos; then ``n_phalanges`` capsule links on flexion hinges (axis +y of the
  dovetail-rotated frame, range [−flex_backstop, flex_max], elastic both ways about straight:
  the soft joints; the links carry their own weight). One fixed
  tendon ``flex`` sums the 8 flexion angles and one tendon motor pulls it (the underactuated,
  adaptive differential). Sites ``r_j0 … r_j4`` / ``l_j0 … l_j4`` mark joints and tips for the FK
  test.

The palm and the scoop use ``gravcomp`` (the arm carries the palm; the scoop motor's position loop
holds the 80 g scoop, whose weight would bend its 30 N m/rad servo by 2 mrad); the fingers do not
(``PhysicsConfig.finger_gravcomp``). Scenes add the sliding plane (a
plane geom whose frame is P), optional boxes (walls, obstacles) and the object as a free body
made of its convex parts (inline meshes) with its total mass split over the parts by volume.

Run ``python -m scoopjax.sim.mjcf --write`` to regenerate ``models/ssg_hand.xml``.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path
from typing import Sequence

import numpy as np

from scoopjax.model.hand import HandParams
from scoopjax.spatial import mujoco_quat

# Collision bits (contype / conaffinity): env = table and walls, obj = objects, hand = palm and
# scoop, scoop, finger_r, finger_l, palm. The fingers' distal links collide with the palm
# (``PhysicsConfig.finger_palm_contact``); the first phalanx, mounted on it, never does.
_ENV, _OBJ, _HAND, _SCOOP, _FR, _FL, _PALM = 1, 2, 4, 8, 16, 32, 64

ACTUATORS = (
    "wrist_x", "wrist_y", "wrist_z", "wrist_yaw", "wrist_pitch", "wrist_roll",
    "dove_r", "dove_l", "tendon", "scoop",
)
"""Actuator names, in the order of the control vector."""

WRIST_JOINTS = ACTUATORS[:6]
"""The six wrist joints (the arm stand-in), in chain order."""


@dataclasses.dataclass(frozen=True)
class PhysicsConfig:
    """Physics settings of the generated scene model (SI units).

    Example:
      >>> cfg = PhysicsConfig(timestep=0.004)
      >>> cfg.timestep, cfg.iterations
      (0.004, 20)
    """

    timestep: float = 0.002
    """Integration step (s); 4 ms also works for boxes (``docs/simulation.md``)."""
    iterations: int = 20
    """Newton iterations (≥ 12 needed, 20 is safe)."""
    ls_iterations: int = 10
    """Line-search iterations (≥ 6 needed)."""
    wrist_kp: float = 5000.0
    """Stiffness of the in-plane wrist slides (N/m)."""
    wrist_kv: float = 120.0
    """Damping of the in-plane wrist slides (N s/m)."""
    normal_kp: float = 400.0
    """Stiffness of the soft normal axis (N/m); kp × press depth = pressing force."""
    normal_kv: float = 40.0
    """Damping of the normal axis (N s/m)."""
    rot_kp: float = 300.0
    """Stiffness of the wrist hinges (N m/rad)."""
    rot_kv: float = 6.0
    """Damping of the wrist hinges (N m s/rad)."""
    dove_kp: float = 5.0
    """Dovetail servo stiffness (N m/rad)."""
    dove_kv: float = 0.3
    """Dovetail servo damping (N m s/rad)."""
    flex_stiffness: float = 0.3
    """Stiffness of each soft flexion joint, both ways about straight (N m/rad). The SSG's fingers are
    rigid modules joined by flexible TPU joints (Turco et al., Sec. II-A; Achilli et al., Robotics
    2020, 9(4):105): a TPU flexure (Shore 95A, E ≈ 26–50 MPa) about 16 mm wide, 3 mm thick and 5 mm
    long bends with E·I/l ≈ 0.19–0.36 N m/rad; 0.3 is inside that range. It carries the finger's own
    weight without ``gravcomp``: a horizontal finger of four 8 g links loads its proximal joint with
    0.008 × 9.81 × (22.5 + 67.5 + 112.5 + 157.5 mm) ≈ 0.028 N m, a 5° bend (the first releases'
    0.04 N m/rad would bend it by ≈ 1 rad, hence their gravcomp). ``docs/simulation.md``, "Fingers";
    ``benchmarks/results/sim_fidelity.md`` has the fixed-plan counts with 0.15, 0.25 and 0.4."""
    flex_damping: float = 0.01
    """Damping of each flexion joint (N m s/rad)."""
    flex_backstop: float = math.radians(20.0)
    """How far each flexion joint may bend backward, past straight (rad): the joint is elastic both
    ways about straight (``flex_stiffness``) and stops where the rigid modules' back faces meet
    (``docs/simulation.md``, "Fingers": a ≈ 3 mm gap 8 mm from the flexure closes at ≈ 20°)."""
    finger_gravcomp: bool = False
    """Compensate the fingers' weight (the first releases did, with joints too soft to carry it).
    Off: the fingers carry their own weight on their joints (``docs/simulation.md``)."""
    tendon_max: float = 0.5
    """Upper bound of the tendon motor's control (N m of joint torque per unit coefficient); above
    ``ControllerConfig.tendon_force``."""
    scoop_kp: float = 30.0
    """Scoop hinge servo stiffness (N m/rad)."""
    scoop_kv: float = 1.0
    """Scoop hinge servo damping (N m s/rad)."""
    scoop_force: float = 1.5
    """Torque limit of the scoop servo (N m): three times what lifting the heaviest Table II object
    (510 g) at the scoop centre needs (0.51 × 9.81 × 0.08 ≈ 0.4 N m), so the scoop can still cage
    it, but not the first release's 3 N m that threw light objects."""
    scoop_friction: float = 0.3
    """Scoop friction: a smooth sheet on plastic, cardboard or fruit skin (0.2–0.4); applied with
    ``priority`` so it wins over the object's own friction on the scoop (``docs/simulation.md``)."""
    scoop_solref: tuple[float, float] = (0.02, 1.0)
    """Contact ``solref`` of the scoop's geoms (time constant s, damping ratio); with ``priority``
    it governs the scoop's contacts with the table and with objects."""
    object_friction: float = 0.8
    """Friction of the object and the table."""
    finger_friction: float = 0.8
    """Friction of the finger links."""
    object_solref: tuple[float, float] = (0.02, 1.0)
    """Contact ``solref`` (time constant s, damping ratio) of the object's geoms; larger = softer."""
    palm_mass: float = 0.3
    """Palm mass (kg), gravity-compensated: the arm carries the palm (the wrist servos stand in for
    an arm's position control, which compensates its payload)."""
    palm_bevel: float = 0.0
    """Largest backward pitch (α = −palm_bevel, rad) at which the palm must clear the table; 0 (the
    default) is the single palm box of ``HandParams``, which dips 5.3 mm into the table at
    α = −20°. With ``math.radians(20)`` the palm is two boxes, a full-height front slab thin enough
    not to dip and a back slab with its bottom raised just enough (``palm_boxes``). Not the default
    yet: with it, C and MJX agreed on 13/16 plans of ``agreement_plans`` (16/16 with the plain box;
    the flipped labels are borderline slips, see ``benchmarks/results/sim_fidelity.md``)."""
    scoop_mass: float = 0.08
    """Scoop mass (kg), gravity-compensated."""
    phalanx_mass: float = 0.008
    """Mass of each phalanx (kg): a 45 mm printed module of 16 mm diameter (1.1e-5 m³ as a capsule)
    at ≈ 0.6 of solid PLA's 1240 kg/m³ (shell, infill and the tendon channel), with its TPU joint.
    Carried by the finger joints (``finger_gravcomp`` off)."""
    finger_palm_contact: bool = True
    """The distal phalanges collide with the palm (the first, mounted on it, is excluded). A real
    finger cannot curl through the palm it is mounted on; the planning model stops a link at the
    palm too (``docs/model.md``). Without it (the first releases) a finger that closed on nothing curled
    all its joints to their 60° limits, its last two links inside the palm box, so an object
    caged against the palm face could not touch it."""
    mjx_capsule_guard: bool = True
    """MJX backend only: guard MJX's capsule–convex collision against the false negative described
    in ``scoopjax.sim.mjx_collision`` (False = MJX as shipped; the MJCF is the same either way)."""


def _f(v: float) -> str:
    """A float formatted for MJCF (enough digits for 1e-9 m)."""
    s = f"{float(v):.10g}"
    return "0" if s == "-0" else s


def _v(vals: Sequence[float]) -> str:
    return " ".join(_f(v) for v in vals)


def _hand_params_np(hand: HandParams) -> dict:
    return {f.name: (float(getattr(hand, f.name)) if f.name != "n_phalanges" else int(hand.n_phalanges))
            for f in dataclasses.fields(hand)}


def _hand_body(hand: HandParams, cfg: PhysicsConfig, indent: str) -> str:
    """The ``palm`` body with the wrist, scoop and fingers (MJCF text)."""
    p = _hand_params_np(hand)
    L, w, t, wl = p["scoop_length"], p["scoop_half_width"], p["scoop_thickness"], p["scoop_wedge_length"]
    pd, ph = p["palm_depth"], p["palm_height"]
    lp, r, n = p["phalanx_length"], p["finger_radius"], p["n_phalanges"]
    plate = L - wl
    i1, i2 = indent + "  ", indent + "    "
    palm_bits = _HAND | (_PALM if cfg.finger_palm_contact else 0)
    finger_aff = _ENV | _OBJ | _SCOOP | (_PALM if cfg.finger_palm_contact else 0)
    fgc = ' gravcomp="1"' if cfg.finger_gravcomp else ""  # the fingers carry their own weight (PhysicsConfig)
    s = [
        f'{indent}<body name="palm" pos="0 0 0" gravcomp="1">',
        f'{i1}<joint name="wrist_x" type="slide" axis="1 0 0" armature="0.05"/>',
        f'{i1}<joint name="wrist_y" type="slide" axis="0 1 0" armature="0.05"/>',
        f'{i1}<joint name="wrist_z" type="slide" axis="0 0 1" armature="0.05"/>',
        f'{i1}<joint name="wrist_yaw" type="hinge" axis="0 0 1" armature="0.01"/>',
        f'{i1}<joint name="wrist_pitch" type="hinge" axis="0 1 0" armature="0.01"/>',
        f'{i1}<joint name="wrist_roll" type="hinge" axis="1 0 0" armature="0.01"/>',
        *[f'{i1}<geom name="{nm}" type="box" pos="{_v(c)}" size="{_v(hs)}" mass="{_f(mass)}" contype="{palm_bits}"'
          f' conaffinity="{_ENV | _OBJ}" friction="{_f(cfg.finger_friction)} 0.005 0.0001" rgba="0.3 0.3 0.35 1"/>'
          for nm, c, hs, mass in _palm_geoms(hand, cfg)],
        f'{i1}<site name="wrist_ft" pos="{_v([-pd, 0, ph / 2])}" size="0.005"/>',
        f'{i1}<site name="hand_u" pos="0 0 0" size="0.002"/>',
        f'{i1}<body name="scoop" pos="0 0 0" gravcomp="1">',
        f'{i2}<joint name="scoop_hinge" type="hinge" axis="0 -1 0" range="-0.6 2.2" limited="true" armature="0.002"/>',
        f'{i2}<geom name="scoop_plate" type="box" pos="{_v([plate / 2, 0, -t / 2])}" size="{_v([plate / 2, w, t / 2])}"'
        f' mass="{_f(cfg.scoop_mass * plate / L)}" contype="{_HAND | _SCOOP}" conaffinity="{_ENV | _OBJ}" priority="1"'
        f' friction="{_f(cfg.scoop_friction)} 0.005 0.0001" solref="{_v(cfg.scoop_solref)}" rgba="0.85 0.55 0.2 1"/>',
        f'{i2}<geom name="scoop_wedge" type="mesh" mesh="scoop_wedge" mass="{_f(cfg.scoop_mass * wl / L)}"'
        f' contype="{_HAND | _SCOOP}" conaffinity="{_ENV | _OBJ}" priority="1"'
        f' friction="{_f(cfg.scoop_friction)} 0.005 0.0001" solref="{_v(cfg.scoop_solref)}" rgba="0.85 0.55 0.2 1"/>',
        f'{i2}<site name="hand_h" pos="0 0 0" size="0.002"/>',
        f'{i1}</body>',
    ]
    for side, sign, lo, hi, bits, other in (("r", -1.0, -math.pi, 0.0, _FR, _FL), ("l", 1.0, 0.0, math.pi, _FL, _FR)):
        s.append(f'{i1}<body name="finger_{side}" pos="{_v([0, sign * p["finger_base_y"], p["finger_base_z"]])}"{fgc}>')
        s.append(f'{i2}<inertial pos="0 0 0" mass="0.005" diaginertia="1e-7 1e-7 1e-7"/>')
        s.append(f'{i2}<joint name="dove_{side}" type="hinge" axis="-1 0 0" range="{_v([lo, hi])}" limited="true" armature="0.002"/>')
        s.append(f'{i2}<site name="{side}_j0" pos="0 0 0" size="0.002"/>')
        ind = i2
        for j in range(1, n + 1):
            pos = "0 0 0" if j == 1 else _v([lp, 0, 0])
            s.append(f'{ind}<body name="{side}{j}" pos="{pos}"{fgc}>')
            ind2 = ind + "  "
            s.append(
                f'{ind2}<joint name="flex_{side}{j}" type="hinge" axis="0 1 0" range="{_f(-cfg.flex_backstop)} {_f(p["flex_max"])}" limited="true"'
                f' stiffness="{_f(cfg.flex_stiffness)}" damping="{_f(cfg.flex_damping)}" armature="0.0005"/>'
            )
            s.append(
                f'{ind2}<geom name="{side}{j}" type="capsule" fromto="0 0 0 {_f(lp)} 0 0" size="{_f(r)}"'
                f' mass="{_f(cfg.phalanx_mass)}" contype="{_HAND | bits}" conaffinity="{finger_aff | other}"'
                f' friction="{_f(cfg.finger_friction)} 0.005 0.0001" rgba="0.2 0.5 0.8 1"/>'
            )
            if j > 1:
                s.append(f'{ind2}<site name="{side}_j{j - 1}" pos="0 0 0" size="0.002"/>')
            ind = ind2
        s.append(f'{ind}<site name="{side}_j{n}" pos="{_v([lp, 0, 0])}" size="0.002"/>')
        for _ in range(n, 0, -1):
            ind = ind[:-2]
            s.append(f"{ind}</body>")
        s.append(f"{i1}</body>")
    s.append(f"{indent}</body>")
    return "\n".join(s)


def palm_boxes(hand: HandParams, bevel: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """The palm's collision boxes in U (m): (centre, half sizes) of each.

    Pitched back by ``bevel`` about the hinge line, a point (x, z) of U rises x·sin(bevel) +
    z·cos(bevel) above H, which sits ``scoop_thickness`` above the plane. So the front slab
    (full height, the face caged objects are pushed against) is at most
    scoop_thickness / sin(bevel) deep, and the back slab's bottom is raised to
    (palm_depth·sin(bevel) − scoop_thickness) / cos(bevel). Without bevel, or where the plain box
    already clears, the one box x ∈ [−palm_depth, 0], z ∈ [0, palm_height].

    Args:
      hand: the hand dimensions.
      bevel: the largest backward pitch to clear (rad), ≥ 0.

    Returns:
      One or two ((3,) centre, (3,) half sizes) pairs.

    Example:
      >>> [(c.round(5).tolist(), h.round(5).tolist()) for c, h in palm_boxes(HandParams(), math.radians(20.0))]
      [([-0.00219, 0.0, 0.05], [0.00219, 0.06, 0.05]), ([-0.01219, 0.0, 0.05284], [0.00781, 0.06, 0.04716])]
    """
    p = _hand_params_np(hand)
    pd, pw, ph, t = p["palm_depth"], p["palm_half_width"], p["palm_height"], p["scoop_thickness"]
    if not 0.0 <= bevel < math.pi / 2:
        raise ValueError(f"palm bevel must be in [0, pi/2) rad, got {bevel}")
    box = lambda x0, x1, z0: (np.array([(x0 + x1) / 2, 0.0, (z0 + ph) / 2]), np.array([(x1 - x0) / 2, pw, (ph - z0) / 2]))
    if pd * math.sin(bevel) <= t:
        return [box(-pd, 0.0, 0.0)]
    front = t / math.sin(bevel)
    zb = (pd * math.sin(bevel) - t) / math.cos(bevel)
    return [box(-front, 0.0, 0.0), box(-pd, -front, zb)]


def _palm_geoms(hand: HandParams, cfg: PhysicsConfig) -> list[tuple[str, np.ndarray, np.ndarray, float]]:
    """(name, centre, half sizes, mass) of the palm boxes; names ``palm``, ``palm_back``."""
    boxes = palm_boxes(hand, cfg.palm_bevel)
    vol = np.array([np.prod(h) for _, h in boxes])
    names = ["palm", "palm_back"]
    return [(names[i], c, h, cfg.palm_mass * vol[i] / vol.sum()) for i, (c, h) in enumerate(boxes)]


def _wedge_vertices(hand: HandParams) -> np.ndarray:
    """(6, 3) knife-edge bevel vertices in H (m): ``scoop_thickness`` at the root, 0 at the tip."""
    p = _hand_params_np(hand)
    L, w, t, wl = p["scoop_length"], p["scoop_half_width"], p["scoop_thickness"], p["scoop_wedge_length"]
    x0 = L - wl
    return np.array([[x0, -w, 0], [x0, w, 0], [x0, -w, -t], [x0, w, -t], [L, -w, -t], [L, w, -t]])


def _tendon_actuators_sensors(hand: HandParams, cfg: PhysicsConfig) -> tuple[str, str]:
    n = int(hand.n_phalanges)
    joints = "\n".join(f'      <joint joint="flex_{s}{j}" coef="1"/>' for s in "rl" for j in range(1, n + 1))
    tendon = f'  <tendon>\n    <fixed name="flex">\n{joints}\n    </fixed>\n  </tendon>'
    a = [
        f'    <position name="wrist_x" joint="wrist_x" kp="{_f(cfg.wrist_kp)}" kv="{_f(cfg.wrist_kv)}"/>',
        f'    <position name="wrist_y" joint="wrist_y" kp="{_f(cfg.wrist_kp)}" kv="{_f(cfg.wrist_kv)}"/>',
        f'    <position name="wrist_z" joint="wrist_z" kp="{_f(cfg.normal_kp)}" kv="{_f(cfg.normal_kv)}"/>',
        f'    <position name="wrist_yaw" joint="wrist_yaw" kp="{_f(cfg.rot_kp)}" kv="{_f(cfg.rot_kv)}"/>',
        f'    <position name="wrist_pitch" joint="wrist_pitch" kp="{_f(cfg.rot_kp)}" kv="{_f(cfg.rot_kv)}"/>',
        f'    <position name="wrist_roll" joint="wrist_roll" kp="{_f(cfg.rot_kp)}" kv="{_f(cfg.rot_kv)}"/>',
        f'    <position name="dove_r" joint="dove_r" kp="{_f(cfg.dove_kp)}" kv="{_f(cfg.dove_kv)}"/>',
        f'    <position name="dove_l" joint="dove_l" kp="{_f(cfg.dove_kp)}" kv="{_f(cfg.dove_kv)}"/>',
        f'    <motor name="tendon" tendon="flex" gear="1" ctrlrange="0 {_f(cfg.tendon_max)}" ctrllimited="true"/>',
        f'    <position name="scoop" joint="scoop_hinge" kp="{_f(cfg.scoop_kp)}" kv="{_f(cfg.scoop_kv)}"'
        f' forcerange="{_v([-cfg.scoop_force, cfg.scoop_force])}" forcelimited="true"/>',
    ]
    act = "  <actuator>\n" + "\n".join(a) + "\n  </actuator>"
    return tendon, act


def _contact_excludes(hand: HandParams, cfg: PhysicsConfig) -> str:
    """The ``<contact>`` block: the first phalanges are mounted on the palm (their base capsule
    overlaps its front face by construction), so they never collide with it."""
    if not cfg.finger_palm_contact:
        return ""
    ex = "".join(f'    <exclude body1="palm" body2="{s}1"/>\n' for s in "rl")
    return "  <contact>\n" + ex + "  </contact>\n"


def _header(name: str, cfg: PhysicsConfig) -> str:
    return (
        f'<mujoco model="{name}">\n'
        '  <compiler angle="radian" autolimits="true"/>\n'
        f'  <option timestep="{_f(cfg.timestep)}" integrator="implicitfast" solver="Newton"'
        f' iterations="{cfg.iterations}" ls_iterations="{cfg.ls_iterations}"/>\n'
    )


def hand_mjcf(hand: HandParams | None = None, cfg: PhysicsConfig | None = None) -> str:
    """MJCF text of the SSG alone (wrist, palm, scoop, fingers, tendon, actuators, wrist F/T).

    Args:
      hand: the hand dimensions (default ``HandParams()``).
      cfg: physics settings (default ``PhysicsConfig()``).

    Returns:
      A self-contained MJCF string; ``models/ssg_hand.xml`` is this for the defaults.

    Example:
      >>> import mujoco
      >>> m = mujoco.MjModel.from_xml_string(hand_mjcf())
      >>> m.nu
      10
    """
    hand = HandParams() if hand is None else hand
    cfg = PhysicsConfig() if cfg is None else cfg
    tendon, act = _tendon_actuators_sensors(hand, cfg)
    return (
        _header("ssg_hand", cfg)
        + "  <asset>\n"
        + f'    <mesh name="scoop_wedge" vertex="{_v(_wedge_vertices(hand).ravel())}"/>\n'
        + "  </asset>\n"
        + "  <worldbody>\n"
        + _hand_body(hand, cfg, "    ")
        + "\n  </worldbody>\n"
        + _contact_excludes(hand, cfg)
        + tendon + "\n" + act + "\n"
        + _ft_sensors()
        + "</mujoco>\n"
    )


def _ft_sensors(extra: str = "") -> str:
    return (
        "  <sensor>\n"
        '    <force name="wrist_force" site="wrist_ft"/>\n'
        '    <torque name="wrist_torque" site="wrist_ft"/>\n'
        '    <framepos name="hand_pos" objtype="site" objname="hand_h"/>\n'
        '    <framequat name="hand_quat" objtype="site" objname="hand_h"/>\n'
        + extra
        + "  </sensor>\n"
    )


def scene_mjcf(scene, hand: HandParams | None = None, cfg: PhysicsConfig | None = None) -> str:
    """MJCF text of a full scene: the SSG, the sliding plane, boxes and the object.

    Args:
      scene: a ``scoopjax.sim.scene.SimScene``.
      hand: the hand dimensions (default ``HandParams()``).
      cfg: physics settings (default ``PhysicsConfig()``).

    Returns:
      A self-contained MJCF string (object parts as inline convex meshes).

    Example:
      >>> import mujoco
      >>> from scoopjax.sim.scene import SimScene
      >>> m = mujoco.MjModel.from_xml_string(scene_mjcf(SimScene.box()))
      >>> m.body("object").name, m.nu
      ('object', 10)
    """
    hand = HandParams() if hand is None else hand
    cfg = PhysicsConfig() if cfg is None else cfg
    tendon, act = _tendon_actuators_sensors(hand, cfg)
    R_wp = scene.R_world_plane
    q_wp = mujoco_quat(R_wp)
    assets = [f'    <mesh name="scoop_wedge" vertex="{_v(_wedge_vertices(hand).ravel())}"/>']
    vols = np.array([_hull_volume(v) for v in scene.parts])
    masses = scene.mass * vols / vols.sum()
    obj_geoms = []
    for i, (verts, m_i) in enumerate(zip(scene.parts, masses, strict=True)):
        assets.append(f'    <mesh name="obj_part{i}" vertex="{_v(np.asarray(verts).ravel())}"/>')
        obj_geoms.append(
            f'      <geom name="obj{i}" type="mesh" mesh="obj_part{i}" mass="{_f(m_i)}" contype="{_OBJ}"'
            f' conaffinity="{_ENV | _HAND | _OBJ}" friction="{_f(cfg.object_friction)} 0.005 0.0001"'
            f' solref="{_v(cfg.object_solref)}" rgba="0.2 0.75 0.3 1"/>'
        )
    boxes = []
    for j, b in enumerate(scene.boxes):
        c, hs = b[0], b[1]
        quat = f' quat="{_v(b[2])}"' if len(b) > 2 else ""  # an oriented box (SimScene.boxes)
        boxes.append(
            f'    <geom name="box{j}" type="box" pos="{_v(c)}"{quat} size="{_v(hs)}" contype="{_ENV}"'
            f' conaffinity="{_OBJ | _HAND}" friction="{_f(cfg.object_friction)} 0.005 0.0001" rgba="0.6 0.6 0.6 1"/>'
        )
    p0 = scene.plane_origin
    ncontact = len(scene.parts)
    pairs = ["scoop_plate", "scoop_wedge"] + [g[0] for g in _palm_geoms(hand, cfg)] + [f"{s}{j}" for s in "rl" for j in range(1, int(hand.n_phalanges) + 1)]
    sens = []
    for i in range(ncontact):
        for g in pairs + ["table"] + [f"box{j}" for j in range(len(scene.boxes))]:  # every support surface is sensed
            sens.append(f'    <contact name="c_obj{i}_{g}" geom1="obj{i}" geom2="{g}" num="1" data="found force"'
                        ' reduce="maxforce"/>')
    extra = (
        '    <framepos name="obj_pos" objtype="body" objname="object"/>\n'
        '    <framequat name="obj_quat" objtype="body" objname="object"/>\n'
        + "".join(f'    <jointpos name="q_{j}" joint="{j}"/>\n' for j in (*WRIST_JOINTS, "scoop_hinge"))
        + '    <actuatorfrc name="f_scoop" actuator="scoop"/>\n'
        + '    <actuatorfrc name="f_wrist_z" actuator="wrist_z"/>\n'
        + "\n".join(sens) + "\n"
    )
    oq = scene.object_quat
    return (
        _header("ssg_scene", cfg)
        + '  <visual><global offwidth="640" offheight="480"/></visual>\n'
        + "  <asset>\n" + "\n".join(assets) + "\n"
        + '    <texture name="grid" type="2d" builtin="checker" rgb1="0.8 0.8 0.8" rgb2="0.7 0.7 0.7" width="256" height="256"/>\n'
        + '    <material name="grid" texture="grid" texrepeat="8 8"/>\n'
        + "  </asset>\n"
        + "  <worldbody>\n"
        + '    <light pos="0 -0.5 1.5" dir="0 0.3 -1"/>\n'
        + f'    <geom name="table" type="plane" pos="{_v(p0)}" quat="{_v(q_wp)}" size="1 1 0.01" contype="{_ENV}"'
        f' conaffinity="{_OBJ | _HAND}" friction="{_f(cfg.object_friction)} 0.005 0.0001" material="grid"/>\n'
        + ("\n".join(boxes) + "\n" if boxes else "")
        + f'    <body name="arm_base" pos="{_v(p0)}" quat="{_v(q_wp)}">\n'
        + _hand_body(hand, cfg, "      ") + "\n"
        + "    </body>\n"
        + f'    <body name="object" pos="{_v(scene.object_pos)}" quat="{_v(oq)}">\n'
        + '      <freejoint name="object"/>\n'
        + "\n".join(obj_geoms) + "\n"
        + "    </body>\n"
        + "  </worldbody>\n"
        + _contact_excludes(hand, cfg)
        + tendon + "\n" + act + "\n"
        + _ft_sensors(extra)
        + "</mujoco>\n"
    )


def _hull_volume(verts: np.ndarray) -> float:
    """Volume of the convex hull of (V, 3) vertices (m³)."""
    from scipy.spatial import ConvexHull

    return float(ConvexHull(np.asarray(verts, dtype=float)).volume)


def default_hand_path() -> Path:
    """Path of the committed ``models/ssg_hand.xml`` in the source tree.

    Returns:
      The absolute path (it need not exist in an installed wheel; see :func:`model_text`).

    Example:
      >>> default_hand_path().name
      'ssg_hand.xml'
    """
    return Path(__file__).resolve().parents[2] / "models" / "ssg_hand.xml"


def model_text(name: str = "ssg_hand.xml") -> str:
    """Text of a file shipped in ``scoopjax.models`` (installed package, else the source tree).

    Args:
      name: the file name inside ``models/``.

    Returns:
      The file's text.

    Example:
      >>> model_text("ssg_hand.xml").startswith('<mujoco model="ssg_hand">')
      True
    """
    import importlib.resources

    try:
        return (importlib.resources.files("scoopjax.models") / name).read_text()
    except ModuleNotFoundError:  # running from a source checkout that is not installed
        return (default_hand_path().parent / name).read_text()


def main(argv: Sequence[str] | None = None) -> None:
    """``python -m scoopjax.sim.mjcf [--write]``: print or write the default hand MJCF.

    Example:
      >>> import contextlib, io
      >>> buf = io.StringIO()
      >>> with contextlib.redirect_stdout(buf):
      ...     main([])
      >>> buf.getvalue() == hand_mjcf()
      True
    """
    ap = argparse.ArgumentParser(description=main.__doc__)
    ap.add_argument("--write", action="store_true", help="write models/ssg_hand.xml")
    args = ap.parse_args(argv)
    xml = hand_mjcf()
    if args.write:
        default_hand_path().write_text(xml)
        print(f"wrote {default_hand_path()}")
    else:
        print(xml, end="")


if __name__ == "__main__":
    main()
