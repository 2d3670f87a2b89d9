"""What every command prints and writes: exit codes, the one-line error, plan summaries, output files.

Degrees and millimetres appear only here and in the commands' printed lines and JSON (labelled
fields); the plans themselves are SI.

Exit codes (the one place they are defined; the README's table copies it):

====  ==========================================================================================
0     success: a grasp was found (and, with ``--simulate``, the simulated execution lifted it)
1     bad input: a file or option value is wrong; one line on stderr names it and the fix
2     usage error: unknown option, missing argument (argparse)
3     no grasp found: the model found no grasp (infeasible, no finger contact, zero fitness);
      the plan is still printed and written, marked ``"grasp_found": false``
4     simulation failed: the plan was executed in physics and the object was not lifted and held
      (with ``--verify``: no candidate lifted the cloud model in the verifier's simulation)
====  ==========================================================================================

With several input files the exit code is the most serious one over the files, in the order
1 > 4 > 3 > 0 (:func:`worst`); every file is still planned.
"""

from __future__ import annotations

import sys

EXIT_OK = 0
"""A grasp was found (and, when simulated, the execution succeeded)."""
EXIT_BAD_INPUT = 1
"""A file or option value is wrong (one line on stderr says which and how to fix it)."""
EXIT_USAGE = 2
"""argparse's usage error."""
EXIT_NO_GRASP = 3
"""The model found no grasp (the plan is written, marked ``grasp_found: false``)."""
EXIT_SIM_FAILED = 4
"""The simulated execution did not lift and hold the object."""
_SEVERITY = (EXIT_OK, EXIT_NO_GRASP, EXIT_SIM_FAILED, EXIT_BAD_INPUT)


def worst(codes: list[int]) -> int:
    """The most serious of several exit codes (1 > 4 > 3 > 0).

    Args:
      codes: exit codes of the files of one call.

    Returns:
      The code to exit with (0 for an empty list).

    Example:
      >>> worst([0, 3, 0]), worst([3, 4]), worst([4, 1, 0]), worst([])
      (3, 4, 1, 0)
    """
    return max(codes, key=_SEVERITY.index, default=EXIT_OK)


def error(command: str, msg: str) -> None:
    """Print the one error line of a command to stderr: ``scoopjax CMD: error: MSG``.

    Args:
      command: the sub-command (``plan``, ``simulate``, ...).
      msg: what is wrong and how to fix it, on one line.

    Example:
      >>> import contextlib, sys
      >>> with contextlib.redirect_stderr(sys.stdout):
      ...     error("plan", "--points 3: give at least 32 (default 1024)")
      scoopjax plan: error: --points 3: give at least 32 (default 1024)
    """
    print(f"scoopjax {command}: error: {msg}", file=sys.stderr)


# --------------------------------------------------------------------------------------------
# Summaries and outputs
# --------------------------------------------------------------------------------------------


def verdict(d: dict) -> str:
    """``GRASP FOUND``, or ``NO GRASP FOUND (reason): do not execute this plan``, of a plan dict.

    Args:
      d: the plan's ``to_dict()`` (``grasp_found``, ``no_grasp_reason``).

    Example:
      >>> verdict({"grasp_found": True}), verdict({"grasp_found": False, "no_grasp_reason": "infeasible"})
      ('GRASP FOUND', 'NO GRASP FOUND (infeasible): do not execute this plan')
    """
    if d["grasp_found"]:
        return "GRASP FOUND"
    return f"NO GRASP FOUND ({d['no_grasp_reason']}): do not execute this plan"


def summary(plan, name: str = "object") -> str:
    """The printed block of one plan: verdict, x in degrees and mm, scores, contacts, search.

    Args:
      plan: a ``scoopjax.Plan``.
      name: what the plan is for (a file name, an object).

    Example:
      >>> from scoopjax import Plan
      >>> print(summary(Plan.zeros(), "mug.ply").splitlines()[0])
      plan for mug.ply: NO GRASP FOUND (infeasible): do not execute this plan
    """
    d = plan.to_dict()
    kinds = ", ".join(d["contact_kinds"]) or "none"
    init = d["initial_best_fitness"]
    search = f"  search: {d['generations']} generations, {d['evaluations']} evaluations; best fitness {d['fitness']:.4f}"
    if init is not None:
        search += f", initial population {init:.4f} (improvement {d['improvement_over_initial']:+.4f})"
    return "\n".join(
        [
            f"plan for {name}: {verdict(d)}",
            f"  θR = {d['theta_r_deg']:8.2f} deg    θL = {d['theta_l_deg']:8.2f} deg",
            f"  d  = {d['d_mm']:8.2f} mm     γ  = {d['gamma_deg']:8.2f} deg    α = {d['alpha_deg']:7.2f} deg",
            f"  fitness = {d['fitness']:.4f}   GII = {d['gii']:.5f}   A_scoop/A_tot = {d['area_ratio']:.3f}",
            f"  contacts: {kinds}",
            search,
        ]
    )


def one_line(plan, name: str) -> str:
    """One plan as one line (a file among several): verdict, fitness, generations, improvement.

    Args:
      plan: a ``scoopjax.Plan``.
      name: the line's label (``[2/5] mug.ply``).

    Example:
      >>> from scoopjax import Plan
      >>> one_line(Plan.zeros(), "mug.ply")
      'mug.ply: NO GRASP (infeasible), fitness 0.0000, 0 generations, improvement +0.0000'
    """
    d = plan.to_dict()
    return (f"{name}: {'grasp' if d['grasp_found'] else 'NO GRASP (' + d['no_grasp_reason'] + ')'}, "
            f"fitness {d['fitness']:.4f}, {d['generations']} generations, "
            f"improvement {d['improvement_over_initial']:+.4f}")


def candidates_table(cands) -> str:
    """Ranked candidates (``plan(..., top_k=K)``) as a table, x in degrees and mm.

    Args:
      cands: a batched ``scoopjax.Plan`` (leading axis K, best first).

    Example:
      >>> import jax, jax.numpy as jnp
      >>> from scoopjax import Plan
      >>> two = jax.tree_util.tree_map(lambda v: jnp.stack([v, v]), Plan.zeros())
      >>> print(candidates_table(two).splitlines()[1])
            1   0.0000     no      0.0      0.0     0.0     0.0     0.0
    """
    rows = ["  rank  fitness  grasp  θR(deg)  θL(deg)   d(mm)  γ(deg)  α(deg)"]
    for i, d in enumerate(cands.to_dict()):
        rows.append(f"  {i + 1:4d}  {d['fitness']:7.4f}  {'yes' if d['grasp_found'] else 'no ':>5}  "
                    f"{d['theta_r_deg']:7.1f}  {d['theta_l_deg']:7.1f}  {d['d_mm']:6.1f}  "
                    f"{d['gamma_deg']:6.1f}  {d['alpha_deg']:6.1f}")
    return "\n".join(rows)


def payload_note(mass_kg: float) -> str | None:
    """The warning line for an object heavier than the scoop's payload, or None.

    Example:
      >>> payload_note(0.2) is None
      True
      >>> print(payload_note(0.8))
      note: the object weighs 800 g, more than the scoop's payload (~500 g: the paper's 510 g pasta pack exceeded it in 6 of 16 failed grasps); expect it to slip or drop
    """
    from scoopjax.model.hand import SCOOP_PAYLOAD_KG  # here: the CLI's startup must not import JAX

    if float(mass_kg) <= SCOOP_PAYLOAD_KG:
        return None
    return (f"note: the object weighs {float(mass_kg) * 1e3:.0f} g, more than the scoop's payload "
            f"(~{SCOOP_PAYLOAD_KG * 1e3:.0f} g: the paper's 510 g pasta pack exceeded it in 6 of 16 failed grasps); "
            "expect it to slip or drop")


def write_outputs(cloud, plan, json_out, png_out, extra=None, *, candidates=None, obstacles=None,
                  trajectory_out=None, up=(0.0, 0.0, 1.0)):
    """Write a plan's files, each only when its path is given, and print ``wrote PATH`` for each.

    Args:
      cloud: (N, 3) the object cloud (m), for the picture and the trajectory.
      plan: the ``scoopjax.Plan``.
      json_out: the plan JSON's path (``plan.to_dict()``, with a grasp the robot's ``robot_poses``
        (the trajectory's ``poses``), plus ``extra`` and ``candidates``), or None.
      png_out: the plan report picture's path (``viz.plot_report``), or None.
      extra: more JSON fields (the source file, the verification, the simulation).
      candidates: a batched ``Plan`` of ranked candidates, written as the JSON's ``candidates``.
      obstacles: (K, 4) obstacle planes (normal, offset) drawn in the picture.
      trajectory_out: the timed waypoints' JSON path (``scoopjax.workflows.trajectory``), or None.
      up: the world direction against gravity, for the trajectory's lift.

    Example:
      >>> import json, os, tempfile
      >>> import numpy as np
      >>> from scoopjax import Plan
      >>> with tempfile.TemporaryDirectory() as tmp:
      ...     path = os.path.join(tmp, "plan.json")
      ...     write_outputs(np.zeros((8, 3)), Plan.zeros(), path, None, {"scale": 1.0})  # doctest: +ELLIPSIS
      ...     d = json.load(open(path))
      wrote .../plan.json
      >>> d["grasp_found"], d["scale"]
      (False, 1.0)
    """
    from scoopjax import io, viz

    if json_out:
        d = plan.to_dict()
        if bool(plan.grasp_found):  # the robot's poses need the cloud: where the slide starts
            from scoopjax.workflows import trajectory

            d["robot_poses"] = trajectory.from_plan(plan, cloud, up=up)["poses"]
        if extra:
            d.update(extra)
        if candidates is not None:
            d["candidates"] = candidates.to_dict()
        io.write_json(json_out, d)
        print(f"wrote {json_out}")
    if png_out:
        import matplotlib

        matplotlib.use("Agg")  # files only: no display needed
        import matplotlib.pyplot as plt

        fig = viz.plot_report(cloud, plan, obstacles=obstacles)
        viz.save(fig, str(png_out))
        plt.close(fig)
        print(f"wrote {png_out}")
    if trajectory_out:
        from scoopjax.workflows import trajectory

        io.write_json(trajectory_out, trajectory.from_plan(plan, cloud, up=up))
        print(f"wrote {trajectory_out}")


def sim_line(r) -> str:
    """The printed line of a simulated execution: SUCCESS or FAILURE, with the reason.

    Args:
      r: a ``scoopjax.sim.SimResult`` (``success``, ``reason``).

    Example:
      >>> from types import SimpleNamespace
      >>> sim_line(SimpleNamespace(success=False, reason="dropped"))
      '  simulated execution (C MuJoCo): FAILURE (dropped)'
    """
    return f"  simulated execution (C MuJoCo): {'SUCCESS' if r.success else 'FAILURE'}" + (f" ({r.reason})" if r.reason else "")
