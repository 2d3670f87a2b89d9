"""The interactive viewer: its page loads and connects in a real headless browser; sliders re-evaluate."""

from __future__ import annotations

import shutil
import socket
import subprocess
import time

import numpy as np
import pytest

viser = pytest.importorskip("viser")

from conftest import sphere_cloud  # noqa: E402
from scoopjax import viewer  # noqa: E402

BROWSERS = ("chromium", "chromium-browser", "chromium-headless-shell", "google-chrome", "google-chrome-stable")
PAGE_TIMEOUT_S = 90  # a cold headless chromium on a loaded 2-core VM


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_viewer_page_connects_in_a_headless_browser():
    browser = next((b for b in map(shutil.which, BROWSERS) if b), None)
    if browser is None:
        pytest.skip("no headless chromium on this machine (.ci/run installs the Debian package when it can)")
    v = viewer.Viewer(sphere_cloud(200), viewer._example_plan(), port=_free_port())
    seen = []
    v.server.on_client_connect(lambda client: seen.append(client.client_id))
    try:
        r = subprocess.run([browser, "--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                            "--virtual-time-budget=15000", "--dump-dom", f"http://127.0.0.1:{v.server.get_port()}/"],
                           capture_output=True, text=True, timeout=PAGE_TIMEOUT_S)
        deadline = time.time() + 5
        while not seen and time.time() < deadline:
            time.sleep(0.1)
    finally:
        v.server.stop()
    assert "<html" in r.stdout.lower()
    assert seen, "the page's script never opened its websocket to the viewer"


@pytest.mark.slow
def test_slider_change_reevaluates_the_model():
    import scoopjax

    cloud = sphere_cloud(300)
    cfg = scoopjax.ModelConfig(n_points=64)
    p = scoopjax.plan(cloud, [0, 0, 1], config=cfg, search=scoopjax.SearchConfig(population_size=8, max_generations=2,
                                                                                   min_generations=2, stall_window=2))
    v = viewer.Viewer(cloud, p.to_dict(), config=cfg, start_server=False)
    x = np.asarray(p.x, np.float64) + [0.1, -0.1, 0.005, 0.3, 0.05]
    m = v.evaluate(x)
    ref = scoopjax.evaluate(x, cloud, [0, 0, 1], config=cfg)
    assert m["fitness"] == float(ref.fitness) and m["gii"] == float(ref.gii)
    assert m["grasp_found"] == (bool(ref.feasible) and float(ref.fitness) > 0 and bool(np.asarray(ref.contact_mask)[:8].any()))
