"""Objects the hand cannot take get an honest "no grasp" with the reason, at the API and the CLI
(issue 28): a cube wider than the scoop in every direction, an object 5 cm above the plane given
for it; the paper's objects in every rest pose, at a table and at a wall, still pass."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st

import scoopjax
from scoopjax import cli
from scoopjax.data import objects
from scoopjax.model.hand import HandParams
from scoopjax.perception import plausibility

WIDTH_TOL_M = 0.004  # sampling, the 1 % percentile trims and the 1° direction grid
SEED = 0


def _cube(side: float, n: int = 3000) -> np.ndarray:
    m = trimesh.creation.box([side, side, side])
    m.apply_translation([0.0, 0.0, side / 2])
    return np.asarray(trimesh.sample.sample_surface(m, n, seed=SEED)[0])


def _ball(offset_z: float = 0.0) -> np.ndarray:
    m = trimesh.creation.icosphere(radius=0.035)
    m.apply_translation([0.0, 0.0, 0.035 + offset_z])
    return np.asarray(trimesh.sample.sample_surface(m, 2000, seed=SEED)[0])


@settings(max_examples=30, deadline=None)
@given(w=st.floats(0.02, 0.15), ratio=st.floats(1.2, 3.0), angle=st.floats(0.0, np.pi),
       tilt=st.floats(-0.8, 0.8))
def test_narrowest_width_is_the_rectangles_short_side(w, ratio, angle, tilt):
    """Oracle: a filled w × l rectangle, turned in its plane and the plane tilted, is w wide
    (less the 1st-99th percentile trims, 2 % of w)."""
    rng = np.random.default_rng(SEED)
    P = rng.uniform([-w * ratio / 2, -w / 2, 0.0], [w * ratio / 2, w / 2, 0.03], (4000, 3))
    c, s = np.cos(angle), np.sin(angle)
    Rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    ct, st_ = np.cos(tilt), np.sin(tilt)
    Rx = np.array([[1, 0, 0], [0, ct, -st_], [0, st_, ct]])
    R = Rx @ Rz
    got = plausibility.narrowest_width(P @ R.T, R @ [0, 0, 1.0])
    assert abs(got - 0.98 * w) <= WIDTH_TOL_M


@pytest.mark.parametrize("side", [0.2, 0.21])
def test_a_cube_wider_than_the_scoop_is_no_grasp(side):
    with pytest.raises(plausibility.NoGrasp, match="exceeds the scoop: 2[01]0 mm"):
        scoopjax.plan(_cube(side), [0, 0, 1])
    with pytest.raises(plausibility.NoGrasp, match="exceeds the scoop"):  # at a wall too
        scoopjax.plan(_cube(side) + [0.0, 0.0, 0.0], [-1, 0, 0])


def test_a_cube_the_scoop_holds_passes():
    assert plausibility.check_points(_cube(0.15), [0, 0, 1], 0.0, max_gap=0.03) is None
    assert HandParams().scoop_length == pytest.approx(0.16)


def test_a_plane_5_cm_below_the_object_is_no_grasp():
    with pytest.raises(plausibility.NoGrasp, match="not touching the plane: its lowest point is 5[0-9] mm"):
        scoopjax.plan(_ball(), [0, 0, 1], plane_offset=-0.05)
    plausibility.check_front_door(_ball(), [0, 0, 1], -0.01)  # 1 cm: a hidden contact, allowed


@pytest.mark.parametrize("name", objects.names())
def test_the_papers_objects_pass_in_every_rest_pose(name):
    o = objects.load(name)
    for pose, T in o.rest_poses.items():
        m = o.mesh.copy()
        m.apply_transform(np.asarray(T))
        P = np.asarray(trimesh.sample.sample_surface(m, 3000, seed=SEED)[0])
        P -= [0.0, 0.0, P[:, 2].min()]
        for n in ([0, 0, 1.0], [-1.0, 0, 0]):
            assert plausibility.check_front_door(P, n) is None, (name, pose, n)


def test_cli_says_no_grasp_with_the_reason_and_exit_3(tmp_path, capsys):
    np.save(tmp_path / "cube.npy", _cube(0.2))
    np.save(tmp_path / "ball.npy", _ball())
    assert cli.main(["plan", str(tmp_path / "cube.npy"), "--plane-normal", "0", "0", "1"]) == 3
    assert "cube.npy: NO GRASP FOUND (exceeds the scoop: 200 mm" in capsys.readouterr().out
    assert cli.main(["plan", str(tmp_path / "ball.npy"), "--plane-normal", "0", "0", "1",
                     "--plane-offset", "-0.05"]) == 3
    assert "ball.npy: NO GRASP FOUND (not touching the plane" in capsys.readouterr().out


def test_a_downward_normal_is_refused_at_the_api_as_at_the_cli(capsys, tmp_path):
    """Issue 28: the API accepted a ceiling normal the CLI refused; both now share one rule."""
    ball = _ball()
    with pytest.raises(ValueError, match="plane_normal 0 0 -1 points down .*flip it"):
        scoopjax.plan(ball, [0, 0, -1])
    with pytest.raises(ValueError, match="points down"):  # a prepared Problem is checked too
        scoopjax.plan(scoopjax.Problem.build(-ball, [0, 0, -1]))
    with pytest.raises(ValueError, match="up must be a finite, non-zero"):
        scoopjax.plan(ball, [0, 0, 1], up=[0, 0, 0])
    # a frame that is not z-up: the same cloud turned so that y is up plans with up=[0, 1, 0]
    turned = ball[:, [0, 2, 1]] * [1, 1, -1]  # z -> y, y -> -z
    assert bool(scoopjax.plan(turned, [0, 1, 0], up=[0, 1, 0]).grasp_found)
    with pytest.raises(ValueError, match="points down"):
        scoopjax.plan(turned, [0, -1, 0], up=[0, 1, 0])
    np.save(tmp_path / "ball.npy", ball)
    assert cli.main(["plan", str(tmp_path / "ball.npy"), "--plane-normal", "0", "0", "-1"]) == 1
    assert "--plane-normal 0 0 -1 points down (against --up 0 0 1)" in capsys.readouterr().err


def test_an_object_over_the_scoops_payload_is_named_before_it_is_simulated(tmp_path, capsys):
    """Issue 28 (too heavy): the paper's payload bound, its 510 g pasta pack, is said before the run."""
    from scoopjax import io, sim
    from scoopjax.cli.format import payload_note
    from scoopjax.model.hand import SCOOP_PAYLOAD_KG

    assert payload_note(SCOOP_PAYLOAD_KG) is None and payload_note(SCOOP_PAYLOAD_KG + 0.01) is not None
    assert objects.load("pasta_pack").mass_kg > SCOOP_PAYLOAD_KG > max(
        objects.load(n).mass_kg for n in objects.names() if n != "pasta_pack")
    path = tmp_path / "p.json"
    io.write_json(path, sim.box_plan(sim.SimScene.from_object("pasta_pack")))
    cli.main(["simulate", str(path), "--object", "pasta_pack", "--force"])
    assert "weighs 510 g, more than the scoop's payload" in capsys.readouterr().err


def test_simulate_names_the_scene_from_mesh_pair_instead_of_counting_it():
    """Issue 28: passing scene_from_mesh's (scene, T) pair to simulate said "got 1 plans but 2 scenes"."""
    from scoopjax import sim
    from scoopjax.sim import mesh as mesh_lib

    pair = mesh_lib.scene_from_mesh(trimesh.creation.box([0.06, 0.06, 0.04]), density=500.0, cache=False)
    with pytest.raises(ValueError, match=r"\(scene, T_sim_file\) pair of sim.mesh.scene_from_mesh.*transform_plan"):
        sim.simulate(sim.box_plan(pair[0]), pair)
    with pytest.raises(ValueError, match="scenes must be SimScene objects .* got str"):
        sim.simulate_batch([sim.box_plan(pair[0])], ["box"])
