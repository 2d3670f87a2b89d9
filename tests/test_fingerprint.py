"""The refactor fingerprint (benchmarks/fingerprint.py): digests see every bit, compare finds changes."""

from __future__ import annotations

import importlib.util
import pathlib

import numpy as np

_PATH = pathlib.Path(__file__).resolve().parents[1] / "benchmarks" / "fingerprint.py"
_spec = importlib.util.spec_from_file_location("fingerprint", _PATH)
fingerprint = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(fingerprint)


def test_digest_sees_one_ulp_a_dtype_and_a_shape():
    a = {"x": np.linspace(0, 1, 7, dtype=np.float32)}
    base = fingerprint._digest(a)
    assert fingerprint._digest({"x": a["x"].copy()}) == base  # equal bytes, equal digest
    b = a["x"].copy()
    b[3] = np.nextafter(b[3], np.float32(2))  # one ulp
    assert fingerprint._digest({"x": b}) != base
    assert fingerprint._digest({"x": a["x"].astype(np.float64)}) != base
    assert fingerprint._digest({"x": a["x"].reshape(7, 1)}) != base
    assert fingerprint._digest({"y": a["x"]}) != base  # the field name is part of the structure


def test_compare_counts_identical_and_names_changed_missing_and_added_items():
    a = {"sets": {"plan": {"p1": {"sha256": "1"}, "p2": {"sha256": "2"}, "gone": {"sha256": "3"}}}}
    b = {"sets": {"plan": {"p1": {"sha256": "1"}, "p2": {"sha256": "X"}, "new": {"sha256": "4"}}}}
    same, differ = fingerprint.compare(a, b)
    assert same == 1
    assert sorted(differ) == ["plan/gone", "plan/new", "plan/p2"]
