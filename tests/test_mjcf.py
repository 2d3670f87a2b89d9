"""The SSG MJCF against the JAX hand model: MuJoCo C forward kinematics vs ``finger_points_h``."""

from __future__ import annotations

import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from scoopjax.model.hand import HandParams, finger_points_h
from scoopjax.sim import mjcf

ATOL_FK = 1e-5  # m; issue 2's requirement (float32 JAX vs float64 MuJoCo is ~1e-8 here)
ATOL_FLAT = 1e-9  # rotation entries; the scoop frame is exactly rot_z(yaw) when β = pitch
N_CASES = 50


def _model_from_package() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(mjcf.model_text("ssg_hand.xml"))


def _qadr(m: mujoco.MjModel, name: str) -> int:
    return int(m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)])


def _site(m: mujoco.MjModel, name: str) -> int:
    return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, name)


def _fk_points_h(m, d, theta, q, alpha, wrist):
    """Finger joint/tip sites expressed in the scoop frame H, after MuJoCo C kinematics."""
    d.qpos[:] = 0.0
    for name, val in zip(("wrist_x", "wrist_y", "wrist_z", "wrist_yaw"), wrist, strict=True):
        d.qpos[_qadr(m, name)] = val
    d.qpos[_qadr(m, "wrist_pitch")] = alpha
    d.qpos[_qadr(m, "scoop_hinge")] = alpha  # scoop flat on the plane: H = U rotated back by α
    d.qpos[_qadr(m, "dove_r")] = theta[0]
    d.qpos[_qadr(m, "dove_l")] = theta[1]
    n = q.shape[1]
    for f, side in enumerate("rl"):
        for j in range(n):
            d.qpos[_qadr(m, f"flex_{side}{j + 1}")] = q[f, j]
    mujoco.mj_kinematics(m, d)
    h = _site(m, "hand_h")
    R, o = d.site_xmat[h].reshape(3, 3), d.site_xpos[h]
    pts = np.array([[R.T @ (d.site_xpos[_site(m, f"{s}_j{j}")] - o) for j in range(n + 1)] for s in "rl"])
    return pts, R


def test_committed_xml_is_the_generated_one():
    committed = mjcf.model_text("ssg_hand.xml")
    assert committed == mjcf.hand_mjcf(), "models/ssg_hand.xml is stale: run python -m scoopjax.sim.mjcf --write"


def test_fk_matches_hand_model():
    hand = HandParams()
    m = _model_from_package()
    d = mujoco.MjData(m)
    rng = np.random.default_rng(0)
    for _ in range(N_CASES):
        theta = np.array([rng.uniform(-np.pi, 0.0), rng.uniform(0.0, np.pi)])
        q = rng.uniform(0.0, float(hand.flex_max), size=(2, hand.n_phalanges))
        alpha = rng.uniform(-np.radians(20), np.radians(20))
        wrist = rng.uniform(-0.3, 0.3, size=3).tolist() + [rng.uniform(-np.pi, np.pi)]
        pts, R = _fk_points_h(m, d, theta, q, alpha, wrist)
        ref = np.asarray(finger_points_h(jnp.asarray(theta), jnp.asarray(q), jnp.asarray(alpha), hand))
        np.testing.assert_allclose(pts, ref, atol=ATOL_FK)
        c, s = np.cos(wrist[3]), np.sin(wrist[3])
        np.testing.assert_allclose(R, [[c, -s, 0], [s, c, 0], [0, 0, 1]], atol=ATOL_FLAT)


def test_fk_matches_non_default_hand():
    """A changed HandParams changes the MJCF consistently (hand-design studies vary them)."""
    hand = HandParams(phalanx_length=0.04, finger_base_y=0.045, finger_base_z=0.09)
    m = mujoco.MjModel.from_xml_string(mjcf.hand_mjcf(hand))
    d = mujoco.MjData(m)
    rng = np.random.default_rng(1)
    for _ in range(10):
        theta = np.array([rng.uniform(-np.pi, 0.0), rng.uniform(0.0, np.pi)])
        q = rng.uniform(0.0, float(hand.flex_max), size=(2, hand.n_phalanges))
        alpha = rng.uniform(-0.3, 0.3)
        pts, _ = _fk_points_h(m, d, theta, q, alpha, [0.0, 0.0, 0.0, 0.0])
        ref = np.asarray(finger_points_h(jnp.asarray(theta), jnp.asarray(q), jnp.asarray(alpha), hand))
        np.testing.assert_allclose(pts, ref, atol=ATOL_FK)


def test_model_structure():
    m = _model_from_package()
    assert [m.actuator(i).name for i in range(m.nu)] == list(mjcf.ACTUATORS)
    assert m.ntendon == 1
    hand = HandParams()
    # The one tendon spans all 2 × n_phalanges flexion joints.
    assert m.tendon_num[0] == 2 * hand.n_phalanges
    lo, hi = m.jnt_range[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "flex_r1")]
    # elastic both ways about straight: the back-stop below 0, the flexion limit above
    assert lo == pytest.approx(-mjcf.PhysicsConfig().flex_backstop) and hi == pytest.approx(float(hand.flex_max))
