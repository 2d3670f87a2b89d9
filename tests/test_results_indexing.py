"""Issue 28's API items: batched results index like sequences (``plan_batch(...)[0]``),
``EvalResult``/``SimResult.to_dict``, ``plan_batch(key=)`` like ``plan``. References: NumPy slicing
of each field, the dataclass fields, ``keys=split(key, B)``; one tiny plan compile (~45 s)."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from scoopjax.model.results import EvalResult, Plan


def _batch(single, n: int, seed: int = 0):
    """A batch of ``n`` copies of ``single`` with distinct random values in every leaf."""
    rng = np.random.default_rng(seed)
    return jax.tree_util.tree_map(lambda v: jnp.asarray(rng.normal(size=(n,) + np.shape(v))).astype(jnp.asarray(v).dtype),
                                  single)


def _eval_single() -> EvalResult:
    shapes = {"contact_points": (10, 3), "contact_normals": (10, 3), "contact_mask": (10,), "q": (2, 4),
              "T_world_hand": (4, 4)}
    return EvalResult(**{f.name: jnp.zeros(shapes.get(f.name, ()), bool if f.name in ("feasible", "contact_mask")
                                           else jnp.float32) for f in dataclasses.fields(EvalResult)})


@pytest.mark.parametrize("kind", ["plan", "eval"])
def test_indexing_a_batch_equals_slicing_each_field(kind):
    single = Plan.zeros() if kind == "plan" else _eval_single()
    pb = _batch(single, 3)
    assert len(pb) == 3
    for i, item in enumerate(pb):
        for f in dataclasses.fields(pb):
            np.testing.assert_array_equal(np.asarray(getattr(item, f.name)), np.asarray(getattr(pb, f.name))[i])
            np.testing.assert_array_equal(np.asarray(getattr(pb[i], f.name)), np.asarray(getattr(pb, f.name))[i])
    sl = pb[1:]
    assert len(sl) == 2 and np.array_equal(np.asarray(sl.fitness), np.asarray(pb.fitness)[1:])
    assert bool(single) and bool(pb)  # truthiness is not the length
    with pytest.raises(TypeError, match="single"):
        single[0]
    with pytest.raises(TypeError, match="single"):
        len(single)


def test_eval_result_to_dict_matches_its_fields():
    r = _batch(_eval_single(), 2, seed=1)
    r = dataclasses.replace(r, contact_mask=jnp.zeros((2, 10), bool).at[0, 1].set(True).at[1, 8].set(True))
    ds = r.to_dict()
    assert [d["contact_kinds"] for d in ds] == [["finger_r2"], ["support"]]
    for i, d in enumerate(ds):
        assert d["fitness"] == float(np.asarray(r.fitness)[i])
        np.testing.assert_array_equal(d["contact_points_m"], np.asarray(r.contact_points)[i][np.asarray(r.contact_mask)[i]])
        np.testing.assert_allclose(d["finger_q_deg"], np.degrees(np.asarray(r.q)[i]), rtol=1e-6)
        assert np.asarray(d["T_world_hand"]).shape == (4, 4)


def test_sim_result_to_dict_is_strict_json_of_its_fields():
    import json
    import math

    from scoopjax.sim.scoring import ContactEvent, SimResult

    r = SimResult(False, "dropped", np.arange(3.0), np.zeros((3, 7)), np.ones((3, 7)), np.zeros((3, 3)),
                  (ContactEvent("scoop_object", 0.5), ContactEvent("dropped", 2.25)), -0.01, float("nan"),
                  {"step_s": 0.1}, "mujoco", start_collisions=("palm",), steps=3, disturbance=None)
    d = json.loads(json.dumps(r.to_dict(), allow_nan=False))  # NaN would fail strict JSON
    for f in dataclasses.fields(SimResult):
        v = getattr(r, f.name)
        if isinstance(v, np.ndarray) or f.name == "qpos":
            assert f.name not in d
        elif isinstance(v, float) and math.isnan(v):
            assert d[f.name] is None
        elif f.name == "contact_events":
            assert d[f.name] == [{"name": "scoop_object", "time_s": 0.5}, {"name": "dropped", "time_s": 2.25}]
        else:
            assert d[f.name] == (list(v) if isinstance(v, tuple) else v), f.name
    full = r.to_dict(arrays=True)
    assert full["object_trajectory"] == np.zeros((3, 7)).tolist() and full["qpos"] is None


def test_plan_batch_takes_one_key_like_plan():
    """``plan_batch(key=k)`` plans problem i with ``split(k, B)[i]``, the same bits as ``keys=``."""
    from conftest import sphere_cloud

    import scoopjax

    cfg = scoopjax.ModelConfig(n_points=64, area_grid=32)  # tiny: plumbing, not quality
    search = scoopjax.SearchConfig(population_size=8, max_generations=2, min_generations=1, stall_window=1)
    pts, k = sphere_cloud(128), jax.random.key(7)
    a = scoopjax.plan_batch([pts, pts], [0, 0, 1], key=k, config=cfg, search=search)
    b = scoopjax.plan_batch([pts, pts], [0, 0, 1], keys=jax.random.split(k, 2), config=cfg, search=search)
    for f in dataclasses.fields(a):
        np.testing.assert_array_equal(np.asarray(getattr(a, f.name)), np.asarray(getattr(b, f.name)))
    with pytest.raises(ValueError, match="either key"):
        scoopjax.plan_batch([pts], [0, 0, 1], key=k, keys=jax.random.split(k, 1), config=cfg, search=search)
