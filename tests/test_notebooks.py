"""Execute every notebook in notebooks/ (a temporary copy; the committed files are not rewritten).

The notebooks use small settings; together they run in a few minutes on a CPU. Kernels share a
temporary JAX compilation cache, so a program one notebook compiled is reused by the next.
"""

from __future__ import annotations

import os
import pathlib
import shutil
import time

import pytest

pytestmark = pytest.mark.slow  # the four notebooks execute end to end (~5 min on 2 cores with the closed-loop physics); CI runs them in its slow pass

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

NOTEBOOKS_DIR = pathlib.Path(__file__).resolve().parents[1] / "notebooks"
NOTEBOOKS = sorted(NOTEBOOKS_DIR.glob("*.ipynb"))
CELL_TIMEOUT_S = 600  # one cell; the first plan call of a kernel compiles for tens of seconds


@pytest.fixture(scope="module")
def kernel_env(tmp_path_factory):
    """Environment for the kernels: headless MuJoCo and a shared JAX compilation cache."""
    cache = tmp_path_factory.mktemp("jax_cache")
    env = {"MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"),
           "JAX_COMPILATION_CACHE_DIR": os.environ.get("JAX_COMPILATION_CACHE_DIR", str(cache)),
           "MPLBACKEND": "module://matplotlib_inline.backend_inline"}
    old = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    yield env
    for k, v in old.items():
        if v is None:
            os.environ.pop(k, None)
        else:
            os.environ[k] = v


def test_notebooks_found():
    assert NOTEBOOKS, f"no notebooks in {NOTEBOOKS_DIR}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_executes(path, tmp_path, kernel_env):
    # the kernel runs in a copy laid out like a clone: notebooks/ beside tests/ (the real captures
    # under tests/data/real are data of the clone, not of the installed package)
    nb_dir = tmp_path / "notebooks"
    nb_dir.mkdir()
    (tmp_path / "tests").symlink_to(NOTEBOOKS_DIR.parent / "tests", target_is_directory=True)
    work = nb_dir / path.name
    shutil.copy(path, work)
    nb = nbformat.read(work, as_version=4)
    client = nbclient.NotebookClient(nb, timeout=CELL_TIMEOUT_S, kernel_name="python3",
                                     resources={"metadata": {"path": str(nb_dir)}})
    t0 = time.perf_counter()
    client.execute()  # raises CellExecutionError naming the failing cell
    nbformat.write(nb, work)
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if o.output_type == "error"]
    assert not errors, f"{path.name}: {errors[0]['ename']}: {errors[0]['evalue']}"
    print(f"{path.name}: {time.perf_counter() - t0:.1f} s")
