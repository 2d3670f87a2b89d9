"""viz.save closes the figures it writes (issue 28: a loop of saves left every figure open)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")  # files only: no display needed

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from scoopjax import viz  # noqa: E402

N_SAVES = 25
"""More than pyplot's 20-figure warning threshold (rcParams['figure.max_open_warning'])."""


def test_save_closes_each_figure(tmp_path):
    before = set(plt.get_fignums())
    for i in range(N_SAVES):
        fig, ax = plt.subplots()
        ax.plot(np.arange(3), np.arange(3) * i)
        viz.save(fig, str(tmp_path / f"f{i}.png"))
    assert set(plt.get_fignums()) == before  # the figure count did not grow
    assert len(list(tmp_path.glob("*.png"))) == N_SAVES
    assert all(f.stat().st_size > 0 for f in tmp_path.glob("*.png"))


def test_save_keeps_the_figure_open_when_asked_and_closes_it_on_a_failed_write(tmp_path):
    fig, _ = plt.subplots()
    viz.save(fig, str(tmp_path / "kept.png"), close=False)
    assert plt.fignum_exists(fig.number)
    plt.close(fig)
    fig, _ = plt.subplots()
    with pytest.raises(ValueError):  # matplotlib: an unknown image format
        viz.save(fig, str(tmp_path / "bad.nosuchformat"))
    assert not plt.fignum_exists(fig.number)
    assert not list(tmp_path.glob("*.nosuchformat*"))  # no partial file left
