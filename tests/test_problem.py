"""scoopjax.Problem: built and validated once on the host, then a traced pytree that evaluate,
plan and plan_batch take; the cloud shortcut gives the same results bit for bit."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import jax
import numpy as np
import pytest

import scoopjax
from scoopjax.model import problem as problem_lib
from scoopjax.planning import planner

CFG = scoopjax.ModelConfig(n_points=64, area_grid=32, slab_tiers=(), area_tiers=())


def _ball(seed: int, n: int = 200) -> np.ndarray:
    v = np.random.default_rng(seed).normal(size=(n, 3))
    return 0.03 * v / np.linalg.norm(v, axis=1, keepdims=True) + [0.0, 0.0, 0.03]


def _xs(seed: int, p: int = 4) -> np.ndarray:
    b = scoopjax.Bounds.default()
    lo, hi = np.asarray(b.lower), np.asarray(b.upper)
    return (lo + np.random.default_rng(seed).random((p, 5)) * (hi - lo)).astype(np.float32)


def test_evaluate_on_problem_equals_cloud_shortcut_and_does_not_recompile():
    c = _ball(0)
    pr = scoopjax.Problem.build(c, [0, 0, 1], config=CFG)
    a = scoopjax.evaluate(_xs(1), pr)
    b = scoopjax.evaluate(_xs(1), c, [0, 0, 1], config=CFG)
    for f, g in zip(jax.tree_util.tree_leaves(a), jax.tree_util.tree_leaves(b), strict=True):
        np.testing.assert_array_equal(np.asarray(f), np.asarray(g))
    n = planner._evaluate_jit._cache_size()
    scoopjax.evaluate(_xs(2), scoopjax.Problem.build(_ball(3), [0, 0, 1], config=CFG))  # other values, same shapes
    assert planner._evaluate_jit._cache_size() == n


def test_repeated_evaluate_keeps_one_device_copy_of_the_problem():
    """evaluate() places a prepared problem (and the hand) on the devices once and reuses that copy:
    the same results on every call, the problem's leaves and equality untouched, and a replaced
    problem (new values) gets its own copy, not the old one's."""
    pr = scoopjax.Problem.build(_ball(0), [0, 0, 1], config=CFG)
    leaves = jax.tree_util.tree_leaves(pr)
    a = scoopjax.evaluate(_xs(1), pr)
    copy = vars(pr)[planner._ON_DEVICES][1]
    b = scoopjax.evaluate(_xs(1), pr)
    assert vars(pr)[planner._ON_DEVICES][1] is copy
    for f, g in zip(jax.tree_util.tree_leaves(a), jax.tree_util.tree_leaves(b), strict=True):
        np.testing.assert_array_equal(np.asarray(f), np.asarray(g))
    assert len(jax.tree_util.tree_leaves(pr)) == len(leaves)
    other = scoopjax.Problem.build(_ball(3), [0, 0, 1], config=CFG)
    moved = dataclasses.replace(pr, cloud=other.cloud)  # a new object: no stale copy carried over
    assert planner._ON_DEVICES not in vars(moved)
    ref = planner._evaluate_jit(jax.numpy.asarray(_xs(1)), moved, scoopjax.HandParams(), objective="fo2")
    np.testing.assert_array_equal(np.asarray(scoopjax.evaluate(_xs(1), moved).fitness), np.asarray(ref.fitness))


def test_problem_fields_are_in_the_plane_frame():
    pr = jax.eval_shape(lambda: scoopjax.Problem.build(_ball(0), [0, 0, 2], config=CFG,
                                                       obstacles=[([1.0, 0, 0], [-0.1, 0, 0])]))
    assert pr.cloud.points_plane.shape == (64, 3) and pr.obstacles_plane.shape == (1, 4)
    assert pr.config == CFG and pr.footprint.occupancy.shape == (32, 32)


@pytest.mark.parametrize("call, message", [
    (lambda pr: scoopjax.evaluate(np.zeros(5), pr, [0, 0, 1]), "leave out plane_normal"),
    (lambda pr: scoopjax.plan(pr, config=CFG), "leave out config"),
    (lambda pr: scoopjax.plan(_ball(0)), "give plane_normal"),
    (lambda pr: scoopjax.plan_batch([pr, pr], [0, 0, 1]), "leave out plane_normals"),
    (lambda pr: scoopjax.plan_batch([_ball(0), pr], [0, 0, 1]), "all clouds or all Problems"),
    (lambda pr: scoopjax.Problem.build(_ball(0) * 1000, [0, 0, 1]), "millimetres"),
    (lambda pr: scoopjax.Problem.build(_ball(0), [0, 0, 1], config="fast"), "config must be"),
    (lambda pr: scoopjax.plan(pr, objective="fo3"), "objective must be one of"),
])
def test_bad_use_raises_one_clear_error(call, message):
    pr = jax.eval_shape(lambda: scoopjax.Problem.build(_ball(0), [0, 0, 1], config=CFG))
    with pytest.raises(ValueError, match=message):
        call(pr)


def test_stack_needs_equal_shapes():
    a = jax.eval_shape(lambda: scoopjax.Problem.build(_ball(0), [0, 0, 1], config=CFG))
    b = jax.eval_shape(lambda: scoopjax.Problem.build(_ball(1), [0, 0, 1], config=CFG,
                                                      obstacles=[([1.0, 0, 0], [-0.1, 0, 0])]))
    with pytest.raises(ValueError, match="obstacle count"):
        problem_lib.stack([a, b])


def test_import_starts_no_jax_backend():
    # ``import scoopjax`` must leave the device count settable (scoopjax.planning.parallel.use_all_cpu_cores).
    code = ("import scoopjax, jax; jax.config.update('jax_num_cpu_devices', 2); "
            "print(len(jax.devices()), sorted(scoopjax.__all__) == sorted(set(scoopjax.__all__)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=300)
    assert out.stdout.split() == ["2", "True"]


def test_import_is_lazy_and_every_public_name_resolves():
    """``import scoopjax`` imports no JAX and no submodule (a command can refuse a bad input before JAX
    loads); each public name is imported on first use, from the module that defines it."""
    code = ("import sys, scoopjax; before = sorted(m for m in sys.modules if m.startswith(('jax', 'scoopjax.'))); "
            "names = {n: getattr(scoopjax, n) for n in scoopjax.__all__}; "
            "print(before, all(n in dir(scoopjax) for n in names), scoopjax.plan.__module__, "
            "scoopjax.Plan.__module__, 'jax' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=300)
    assert out.stdout.split() == ["[]", "True", "scoopjax.api", "scoopjax.model.results", "True"]
    with pytest.raises(AttributeError, match="no attribute 'plann'"):
        scoopjax.plann  # noqa: B018
