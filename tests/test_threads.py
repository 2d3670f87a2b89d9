"""One BLAS thread where the host code asks for it, and the previous counts restored after."""

from __future__ import annotations

import numpy as np
import threadpoolctl

from scoopjax.threads import one_blas_thread


def _blas_threads() -> dict[str, int]:
    return {i["filepath"]: i["num_threads"] for i in threadpoolctl.threadpool_info() if i["user_api"] == "blas"}


def test_one_blas_thread_inside_and_restored_after():
    import scipy.linalg  # noqa: F401 - both OpenBLAS copies (NumPy's and SciPy's) loaded

    before = _blas_threads()
    assert len(before) >= 1
    with one_blas_thread():
        inside = _blas_threads()
        x = np.arange(12.0).reshape(4, 3)
        np.testing.assert_array_equal(x.T @ x, np.einsum("ni,nj->ij", x, x))  # BLAS still computes
    assert set(inside) == set(before) and all(n == 1 for n in inside.values())
    assert _blas_threads() == before
