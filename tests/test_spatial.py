"""Host rotations (``scoopjax.spatial``) against SciPy's ``Rotation`` as the oracle (hypothesis properties)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from scoopjax import spatial

ATOL = 1e-12  # float64 round-off of a few products on unit-size numbers
ATOL_ANGLE = 1e-6  # rad; arccos near 1 loses half the digits (a 1e-12 cosine error is a 1.4e-6 rad angle)
ATOL_NEAR_Z = 1.5e-6  # rotation_to_z returns the identity (or the half turn) within 1e-12 of cos = ±1: ≤ 1.42e-6 rad off

coord = st.floats(-1.0, 1.0, allow_nan=False)
quats = st.tuples(coord, coord, coord, coord).map(np.array)
vectors = st.tuples(coord, coord, coord).map(np.array)


def _unit(q: np.ndarray) -> np.ndarray:
    assume(np.linalg.norm(q) > 0.1)
    return q / np.linalg.norm(q)


def _scipy(q: np.ndarray) -> Rotation:
    return Rotation.from_quat(q, scalar_first=True)


def _same_rotation(qa: np.ndarray, qb: np.ndarray) -> bool:
    """Two unit quaternions are the same rotation (q and −q are)."""
    return min(np.abs(qa - qb).max(), np.abs(qa + qb).max()) <= ATOL * 10


@settings(max_examples=200, deadline=None)
@given(quats)
def test_quat_matrix_is_scipys_matrix(q):
    q = _unit(q)
    np.testing.assert_allclose(spatial.quat_matrix(q), _scipy(q).as_matrix(), atol=ATOL)


@settings(max_examples=100, deadline=None)
@given(st.lists(quats, min_size=1, max_size=5))
def test_quat_matrix_batches_and_quat_to_matrix_normalises(qs):
    q = np.stack(qs)
    assume((np.linalg.norm(q, axis=1) > 0.1).all())
    unit = q / np.linalg.norm(q, axis=1, keepdims=True)
    ref = _scipy(unit).as_matrix()
    np.testing.assert_allclose(spatial.quat_matrix(unit), ref, atol=ATOL)
    np.testing.assert_allclose(spatial.quat_to_matrix(3.0 * q), ref, atol=ATOL)  # not unit: normalised
    np.testing.assert_allclose(spatial.quat_to_matrix(q[0]), ref[0], atol=ATOL)


@settings(max_examples=200, deadline=None)
@given(quats)
def test_matrix_to_quaternion_both_ways_are_scipys_rotation(q):
    q = _unit(q)
    R = _scipy(q).as_matrix()
    ref = _scipy(q).as_quat(scalar_first=True)
    w = spatial.quat_wxyz(R)
    assert w[0] >= 0.0 and _same_rotation(w, ref)
    assert _same_rotation(spatial.mujoco_quat(R), ref)


@settings(max_examples=200, deadline=None)
@given(quats, quats)
def test_quat_mul_is_scipys_composition(p, q):
    p, q = _unit(p), _unit(q)
    np.testing.assert_allclose(spatial.quat_matrix(spatial.quat_mul(p, q)), (_scipy(p) * _scipy(q)).as_matrix(), atol=ATOL)


@settings(max_examples=200, deadline=None)
@given(quats, st.lists(vectors, min_size=1, max_size=4))
def test_quat_rotate_inv_is_scipys_inverse(q, vs):
    q = _unit(q)
    v = np.stack(vs)
    got = spatial.quat_rotate_inv(np.tile(q, (len(v), 1)), v)
    np.testing.assert_allclose(got, _scipy(q).inv().apply(v), atol=ATOL)


@settings(max_examples=100, deadline=None)
@given(st.floats(-2 * math.pi, 2 * math.pi))
def test_quat_about_z_is_scipys_z_rotation(angle):
    assert _same_rotation(spatial.quat_about_z(angle), Rotation.from_euler("z", angle).as_quat(scalar_first=True))


@settings(max_examples=200, deadline=None)
@given(vectors)
def test_rotations_between_z_and_a_direction_are_the_shortest(n):
    n = _unit(n)
    shortest = math.acos(float(np.clip(n[2], -1.0, 1.0)))  # the angle between +z and n
    q = spatial.quat_z_to(n)
    np.testing.assert_allclose(_scipy(q).apply([0.0, 0.0, 1.0]), n, atol=ATOL)
    assert _scipy(q).magnitude() == pytest.approx(shortest, abs=ATOL_ANGLE)
    R = spatial.rotation_to_z(n)
    np.testing.assert_allclose(R @ n, [0.0, 0.0, 1.0], atol=ATOL_NEAR_Z)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=ATOL)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=ATOL)
    assert Rotation.from_matrix(R).magnitude() == pytest.approx(shortest, abs=ATOL_ANGLE)


def test_the_half_turns():
    """n = −z: both directions' special case is a half turn about x."""
    np.testing.assert_array_equal(spatial.quat_z_to(np.array([0.0, 0.0, -1.0])), [0.0, 1.0, 0.0, 0.0])
    np.testing.assert_array_equal(spatial.rotation_to_z([0.0, 0.0, -2.0]), np.diag([1.0, -1.0, -1.0]))


@settings(max_examples=200, deadline=None)
@given(quats, quats)
def test_rotation_angle_is_scipys_relative_magnitude(q0, q):
    q0, q = _unit(q0), _unit(q)
    ref = (_scipy(q0).inv() * _scipy(q)).magnitude()
    assert float(spatial.rotation_angle(q0, q)) == pytest.approx(ref, abs=ATOL_ANGLE)


@settings(max_examples=50, deadline=None)
@given(st.floats(-math.pi, math.pi), st.lists(st.floats(-1, 1), min_size=3, max_size=3))
def test_rotation_angle_is_the_axis_angle(angle, axis):
    """The angle between two orientations is the axis-angle magnitude of the relative rotation."""
    a = np.asarray(axis, float)
    if np.linalg.norm(a) < 1e-3:
        a = np.array([0.0, 0.0, 1.0])
    a /= np.linalg.norm(a)
    q0 = np.array([0.5, 0.5, 0.5, 0.5])
    dq = np.r_[math.cos(angle / 2), math.sin(angle / 2) * a]
    q = np.zeros(4)
    mujoco.mju_mulQuat(q, q0, dq)
    assert float(spatial.rotation_angle(q0, q)) == pytest.approx(abs(angle), abs=1e-6)


def test_pose_dict_round_trips():
    R = Rotation.from_euler("xyz", [0.3, -0.2, 1.1]).as_matrix()
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, [0.1, -0.2, 0.3]
    d = spatial.pose_dict(T)
    np.testing.assert_allclose(spatial.quat_to_matrix(d["quaternion_wxyz"]), R, atol=ATOL)
    assert d["position_m"] == [0.1, -0.2, 0.3] and np.asarray(d["T_world_hand"]).shape == (4, 4)
