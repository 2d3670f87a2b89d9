"""Summaries of trial records (:func:`scoopjax.workflows.trials.run_trials`) by success rule.

The rules themselves and their thresholds live in ``scoopjax.sim.success``; a trial record
carries the outcome of each (``success`` is the paper's rule, ``with_finger`` and
``disturbance`` beside it). Here: the counts under each rule (:func:`rule_counts`), the failure
taxonomy (:func:`taxonomy`) and its markdown table.

Example:
  >>> RULES
  ('paper', 'with_finger', 'disturbance')
"""

from __future__ import annotations

import re
from typing import Iterable, Sequence

import numpy as np

FAILURE_KINDS = ("planner", "pushed_off", "thrown", "dropped", "not_lifted", "diverged")
"""The failure taxonomy of the result tables under the paper's rule (``SimResult.failure`` plus
``planner``); ``dropped`` = picked up, then lost before the end of the hold."""
RULES = ("paper", "with_finger", "disturbance")
"""The success rules reported side by side (``scoopjax.sim.success``)."""


def mean_std(v: Iterable[float]) -> tuple[float, float]:
    """Mean and sample standard deviation (ddof 1; 0 for one value, NaN for none).

    Example:
      >>> mean_std([1.0, 2.0, 3.0]), mean_std([4.0])
      ((2.0, 1.0), (4.0, 0.0))
    """
    a = np.asarray(list(v), float)
    if a.size == 0:
        return float("nan"), float("nan")
    return float(a.mean()), float(a.std(ddof=1)) if a.size > 1 else 0.0


def reason_kind(reason: str) -> str:
    """The simulator's failure reason without its numbers (for tallies).

    Example:
      >>> reason_kind("not lifted: rose 3.2 mm of 50")
      'not lifted'
      >>> reason_kind("pushed 41 mm")
      'pushed # mm'
    """
    return re.sub(r"-?\d+(\.\d+)?", "#", reason.split(":")[0]).strip()


def rule_ok(rec: dict, rule: str) -> bool:
    """A record's outcome under ``rule`` (a planner failure, or a rule not measured, is False).

    Example:
      >>> rule_ok({"success": True, "with_finger": False}, "paper"), rule_ok({"success": True}, "disturbance")
      (True, False)
    """
    return bool(rec.get("success" if rule == "paper" else rule))


def rule_counts(recs: Sequence[dict]) -> dict:
    """``{"paper": "k/n", "with_finger": "k/n", "disturbance": "k/n" or "not run"}`` of records.

    Example:
      >>> rule_counts([{"success": True, "with_finger": True}, {"success": False, "with_finger": False}])
      {'paper': '1/2', 'with_finger': '1/2', 'disturbance': 'not run'}
    """
    out = {}
    for rule in RULES:
        if rule == "disturbance" and not any(r.get("disturbance") is not None for r in recs):
            out[rule] = "not run"
        else:
            out[rule] = f"{sum(rule_ok(r, rule) for r in recs)}/{len(recs)}"
    return out


def failure_kind(rec: dict) -> str:
    """A record's failure kind ("" on success); records of older runs map from their reason.

    Example:
      >>> failure_kind({"success": True}), failure_kind({"success": False, "failure": "thrown"})
      ('', 'thrown')
      >>> failure_kind({"success": False, "reason": "not lifted"})
      'not_lifted'
    """
    if rec.get("success"):
        return ""
    if "failure" in rec:
        return rec["failure"]
    return "not_lifted" if "lifted" in rec.get("reason", "") or "touched" in rec.get("reason", "") else "dropped"


def taxonomy(recs: Sequence[dict]) -> dict:
    """Counts of successes and of each failure kind, plus the slide and force statistics (mm, × weight).

    Example:
      >>> t = taxonomy([{"success": True, "push_mm": 2.0, "weight_g": 100.0, "peak_finger_force_n": 1.962},
      ...               {"success": False, "failure": "planner"}])
      >>> t["success"], t["failures"]["planner"], t["simulated"], t["median_push_mm"], round(t["median_peak_finger_per_weight"], 6)
      (1, 1, 1, 2.0, 2.0)
    """
    kinds = {k: 0 for k in FAILURE_KINDS}
    for r in recs:
        k = failure_kind(r)
        if k:
            kinds[k] = kinds.get(k, 0) + 1
    sim = [r for r in recs if "push_mm" in r]
    push = [r["push_mm"] for r in sim if r["push_mm"] is not None and r["push_mm"] == r["push_mm"]]
    ff = [r["peak_finger_force_n"] / (9.81e-3 * r["weight_g"]) for r in sim if (r.get("peak_finger_force_n") or 0) > 0]
    fs = [r["peak_scoop_force_n"] / (9.81e-3 * r["weight_g"]) for r in sim if (r.get("peak_scoop_force_n") or 0) > 0]
    med = lambda v: float(np.median(v)) if v else float("nan")  # noqa: E731
    return {"trials": len(recs), "success": sum(bool(r.get("success")) for r in recs), "rules": rule_counts(recs),
            "failures": kinds,
            "start_collisions": sum(bool(r.get("start_collisions")) for r in sim), "simulated": len(sim),
            "replanned": sum(bool(r.get("replanned")) for r in recs),
            "median_push_mm": med(push), "median_peak_finger_per_weight": med(ff), "median_peak_scoop_per_weight": med(fs)}


def taxonomy_markdown(rows: Sequence[tuple[str, Sequence[dict]]]) -> list[str]:
    """Markdown table: one row per (label, records) with successes and the failure taxonomy.

    Example:
      >>> taxonomy_markdown([("Exp. 1", [{"success": True}])])[2].split(" | ")[:3]
      ['| Exp. 1', '**1/1**', '0/1']
    """
    L = ["| condition | paper rule | with finger | disturbance | planner (no grasp) | pushed off | thrown | dropped | not lifted "
         "| start collisions | re-planned | median push (mm) | median peak finger / weight | median peak scoop / weight |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for label, recs in rows:
        t = taxonomy(recs)
        f = t["failures"]
        n = t["trials"]
        rc = t["rules"]
        L.append(f"| {label} | **{t['success']}/{n}** | {rc['with_finger']} | {rc['disturbance']} | {f['planner']} | "
                 f"{f['pushed_off']} | {f['thrown']} | {f['dropped']} | "
                 f"{f['not_lifted'] + f['diverged']} | {t['start_collisions']}/{t['simulated']} | "
                 f"{t['replanned']} | {t['median_push_mm']:.1f} | {t['median_peak_finger_per_weight']:.1f} | "
                 f"{t['median_peak_scoop_per_weight']:.1f} |")
    return L
