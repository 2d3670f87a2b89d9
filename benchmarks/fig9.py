"""Fig. 9 of Turco et al. from our simulated Experiment 1: success/failure histograms of θR, θL, d,
γ, α, object height and weight, and the Pearson correlations of θR and θL with the height
(paper: ρ(θR, h) = −0.82, ρ(θL, h) = 0.79).

Reads the Experiment 1 records of ``table3_success.jsonl`` in ``--out`` (run
``table3_success.py`` first); writes ``fig9.png``, ``fig9.md`` and ``fig9_summary.json``.

Usage: ``PYTHONPATH=. python benchmarks/fig9.py [--quick] [--out DIR]``
"""

from __future__ import annotations

import pathlib
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from scoopjax.workflows import records  # noqa: E402
from scoopjax.workflows.records import RESULTS, TrialLog, write_summary  # noqa: E402
from scoopjax.workflows.trials import experiment_parser  # noqa: E402

NAME = "fig9"
VARS = [("theta_r_deg", "θR (deg)"), ("theta_l_deg", "θL (deg)"), ("d_mm", "d (mm)"), ("gamma_deg", "γ (deg)"),
        ("alpha_deg", "α (deg)"), ("height_mm", "height h (mm)"), ("weight_g", "weight w (g)")]
PAPER_RHO = {"theta_r_deg": -0.82, "theta_l_deg": 0.79}
PAPER_FACTS = {"share_theta_in_21deg": (76, 110), "share_d_0_5mm": 0.564}


def pearson(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    if len(a) < 2 or a.std() == 0 or b.std() == 0:
        return float("nan")
    return float(np.corrcoef(a, b)[0, 1])


def stats(recs: list[dict]) -> dict:
    h = [r["height_mm"] for r in recs]
    rho = {f: pearson([r[f] for r in recs], h) for f in PAPER_RHO}
    small = sum(-21 <= r["theta_r_deg"] <= 0 and 0 <= r["theta_l_deg"] <= 21 for r in recs)
    d05 = sum(0 <= r["d_mm"] <= 5 for r in recs)
    return {"n": len(recs), "successes": sum(r["success"] for r in recs), "pearson_with_height": rho,
            "theta_within_21deg": f"{small}/{len(recs)}", "d_in_0_5mm_share": d05 / max(len(recs), 1)}


def plot(recs: list[dict], out: pathlib.Path, st: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = np.array([r["success"] for r in recs], bool)
    n = max(len(recs), 1)
    fig, axes = plt.subplots(2, 4, figsize=(15, 6.5))
    for ax, (f, lbl) in zip(axes.ravel()[:len(VARS)], VARS, strict=True):
        v = np.array([r[f] for r in recs], float)
        bins = np.histogram_bin_edges(v, bins=8) if np.ptp(v) > 0 else np.array([v.min() - 0.5, v.min() + 0.5])
        hs, _ = np.histogram(v[ok], bins)
        hf, _ = np.histogram(v[~ok], bins)
        w = np.diff(bins)
        ax.bar(bins[:-1], hs / n, w * 0.45, align="edge", color="tab:green", label="success")
        ax.bar(bins[:-1] + 0.5 * w, hf / n, w * 0.45, align="edge", color="tab:red", label="failure")
        ax.set_xlabel(lbl)
        ax.set_ylabel("fraction of all trials")
    ax = axes.ravel()[-1]
    h = np.array([r["height_mm"] for r in recs])
    for f, c, lbl in (("theta_r_deg", "tab:orange", "θR"), ("theta_l_deg", "tab:blue", "θL")):
        ax.scatter(h, [r[f] for r in recs], s=10, c=c,
                   label=f"{lbl}: ρ = {st['pearson_with_height'][f]:.2f} (paper {PAPER_RHO[f]})")
    ax.set_xlabel("height h (mm)")
    ax.set_ylabel("finger angle (deg)")
    ax.legend(fontsize=7)
    axes.ravel()[0].legend(fontsize=8)
    fig.suptitle(f"Fig. 9 (simulated Exp. 1): {st['successes']}/{st['n']} successes")
    records.save_figure(fig, out / f"{NAME}.png", dpi=110)


def main(argv=None) -> None:
    ap = experiment_parser(__doc__, RESULTS)
    args = ap.parse_args(argv)
    out = pathlib.Path(args.out)
    src = out / "table3_success.jsonl"
    if not src.exists():
        raise SystemExit(f"{src} not found: run benchmarks/table3_success.py --out {out} first")
    recs = sorted(TrialLog(src).all("exp1/"), key=lambda r: r["id"])
    if not recs:
        raise SystemExit(f"no Experiment 1 records in {src}")
    st = stats(recs)
    plot(recs, out, st)
    rho = st["pearson_with_height"]
    md = "\n".join([
        "# Fig. 9: Experiment 1 variables for successes and failures (simulated)", "",
        f"From {st['n']} Experiment 1 trials in `table3_success.jsonl` ({st['successes']} successes); plot `fig9.png`.", "",
        "| quantity | paper | ours |", "|---|---|---|",
        f"| Pearson ρ(θR, h) | −0.82 | {rho['theta_r_deg']:.2f} |",
        f"| Pearson ρ(θL, h) | 0.79 | {rho['theta_l_deg']:.2f} |",
        f"| trials with θR ∈ [−21°, 0°] and θL ∈ [0°, 21°] | 76/110 | {st['theta_within_21deg']} |",
        f"| share of trials with d ∈ [0, 5] mm | 56.4 % | {100 * st['d_in_0_5mm_share']:.1f} % |", ""])
    (out / f"{NAME}.md").write_text(md)
    write_summary(out, NAME, {"source": str(src.name), **st, "paper": {"pearson_with_height": PAPER_RHO, **PAPER_FACTS}})
    print(md)


if __name__ == "__main__":
    main()
