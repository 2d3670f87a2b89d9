"""Native thread pools of the host code: one BLAS thread where the work is one core's.

NumPy's and SciPy's OpenBLAS start one thread per core, and the extra threads spin between calls.
With one worker process per core (``scoopjax.workflows.dataset``), every worker's second BLAS thread competes
for the other worker's core: with two dataset workers on two cores, segmentation took 0.24–0.25 s
a scene with two BLAS threads per process and 0.17 s with one, and the 2-worker rate with
segmentation rose from 2.9–3.3 to 3.6–3.8 rows/s in an interleaved A/B
(``benchmarks/results/bench_dataset.json``, ``ab_one_blas_thread``). ``scoopjax.perception.segment``
runs under the same limit: alone on a quiet machine it gains little (0.42–0.66 s a 640 × 480
scene against 0.39–0.61 s, within the VM's drift), but on a busy machine the default pool made a
real 640 × 480 capture take 10–20 s instead of 1–2 s, and the second thread burns a core for
nothing (CPU time 0.31 s against 0.15 s a 320 × 240 scene). Results are the same: 24 of 24 test
scenes segment bit-identically with one or two threads.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator


@contextlib.contextmanager
def one_blas_thread() -> Iterator[None]:
    """Run the block with one thread in every loaded BLAS library; the previous counts come back
    on exit (``threadpoolctl.threadpool_limits``).

    SciPy's own OpenBLAS is loaded first, so that the limit reaches it too.

    Example:
      >>> import numpy as np
      >>> with one_blas_thread():
      ...     float(np.ones(3) @ np.ones((3, 3)) @ np.ones(3))
      9.0
    """
    import scipy.linalg  # noqa: F401 - loads SciPy's OpenBLAS, so that the limit reaches it
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        yield
