"""The records of a run of trials: an append-only JSONL log, the summary JSON with the machine
and the commit, and a progress bar.

* :class:`TrialLog` — a JSONL file of per-trial records, appended as trials finish; a rerun skips
  the trial ids already in it (an interrupted run loses nothing).
* :func:`write_summary` — ``<name>_summary.json`` with :func:`git_commit`, :func:`dirty_files`
  and :func:`machine_info`, written atomically.
* :func:`parse_with_out` and :func:`save_figure` — an experiment script's arguments and output
  folder, and its figure written atomically.

Example:
  >>> RESULTS.parts[-2:]
  ('benchmarks', 'results')
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime as _dt
import json
import os
import pathlib
import platform
import subprocess
from typing import Sequence

import numpy as np

from scoopjax.io import atomic_path

ROOT = pathlib.Path(__file__).resolve().parents[2]
"""The checkout the package runs from (its git work tree when installed editable)."""
RESULTS = ROOT / "benchmarks" / "results"
"""Where the benchmark scripts write by default."""


class TrialLog:
    """Append-only JSONL of trial records keyed by ``record["id"]``.

    Example:
      >>> import tempfile
      >>> log = TrialLog(pathlib.Path(tempfile.mkdtemp()) / "t.jsonl")
      >>> log.append({"id": "exp1/apple/0", "success": True})
      >>> log.done("exp1/apple/0"), len(TrialLog(log.path).records)  # a rerun reads it back
      (True, 1)
    """

    def __init__(self, path: pathlib.Path):
        self.path = pathlib.Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.records: dict[str, dict] = {}
        if self.path.exists():
            for line in self.path.read_text().splitlines():
                line = line.strip()
                if not line:
                    continue
                try:
                    r = json.loads(line)
                except json.JSONDecodeError:  # a line cut by an interrupted write
                    continue
                self.records[r["id"]] = r

    def done(self, trial_id: str) -> bool:
        """Whether the log holds a record of ``trial_id``.

        Example:
          >>> import tempfile
          >>> TrialLog(pathlib.Path(tempfile.mkdtemp()) / "t.jsonl").done("a")
          False
        """
        return trial_id in self.records

    def append(self, record: dict) -> None:
        """Append one record (flushed and synced: it survives an interruption).

        Raises:
          ValueError: a NaN or infinite value (not JSON: undefined values are null).

        Example:
          >>> import tempfile
          >>> TrialLog(pathlib.Path(tempfile.mkdtemp()) / "t.jsonl").append({"id": "a", "lift_mm": float("nan")})
          Traceback (most recent call last):
          ...
          ValueError: Out of range float values are not JSON compliant...
        """
        line = json.dumps(record, allow_nan=False)  # NaN is not JSON: undefined values are null
        with self.path.open("a") as f:
            f.write(line + "\n")
            f.flush()
            os.fsync(f.fileno())
        self.records[record["id"]] = record

    def all(self, prefix: str = "") -> list[dict]:
        """The records whose id starts with ``prefix``, in the order they were written.

        Example:
          >>> import tempfile
          >>> log = TrialLog(pathlib.Path(tempfile.mkdtemp()) / "t.jsonl")
          >>> for i in ("exp1/a", "exp2/b", "exp1/c"):
          ...     log.append({"id": i})
          >>> [r["id"] for r in log.all("exp1/")]
          ['exp1/a', 'exp1/c']
        """
        return [r for k, r in self.records.items() if k.startswith(prefix)]


def git_commit() -> str:
    """HEAD, with ``+dirty`` when tracked code (benchmarks/, scoopjax/) differs from it.

    Example:
      >>> c = git_commit(); c == "unknown" or len(c.split("+")[0]) == 40
      True
    """
    try:
        c = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True, check=True).stdout.strip()
        return c + ("+dirty" if dirty_files() else "")
    except Exception:  # noqa: BLE001 - not a git checkout
        return "unknown"


def dirty_files() -> list[str]:
    """Tracked code files modified relative to HEAD (untracked files are ignored).

    Example:
      >>> isinstance(dirty_files(), list)
      True
    """
    try:
        r = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--", "benchmarks", "scoopjax"],
                           cwd=ROOT, capture_output=True, text=True).stdout
        return [ln[3:] for ln in r.splitlines() if ln.strip()]
    except Exception:  # noqa: BLE001
        return []


def machine_info() -> dict:
    """The machine a result was measured on (CPU, memory in GiB, versions, JAX devices).

    Example:
      >>> m = machine_info(); m["cpu_count"] >= 1 and "jax" in m
      True
    """
    import importlib.metadata

    import jax
    import mujoco

    try:
        version = importlib.metadata.version("scoopjax")
    except importlib.metadata.PackageNotFoundError:  # a checkout on PYTHONPATH, not installed
        version = "unknown"
    mem = None
    try:
        with open("/proc/meminfo") as f:
            mem = round(int(f.readline().split()[1]) / 2**20, 1)
    except OSError:
        pass
    cpu = platform.processor()
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "hostname": platform.node(), "platform": platform.platform(), "cpu": cpu,
        "cpu_count": os.cpu_count(), "mem_gib": mem, "python": platform.python_version(),
        "jax": jax.__version__, "jax_devices": [str(d) for d in jax.devices()], "mujoco": mujoco.__version__,
        "scoopjax": version,
    }


def write_summary(out: pathlib.Path, name: str, summary: dict) -> pathlib.Path:
    """Write ``out/<name>_summary.json`` atomically: ``summary`` with the benchmark's name, the
    commit, the machine and the time; a ``_records`` entry is replaced by the trials' own compute
    time (``trials_compute_s``: a resumed rerun's wall time is ~0).

    Example:
      >>> import tempfile
      >>> p = write_summary(pathlib.Path(tempfile.mkdtemp()), "demo", {"_records": [{"plan_s_per_trial": 2.0}]})
      >>> s = json.loads(p.read_text()); p.name, s["benchmark"], s["trials_compute_s"]
      ('demo_summary.json', 'demo', {'plan_s': 2.0, 'sim_s': 0.0})
    """
    recs = summary.pop("_records", None)
    if recs is not None:  # compute time of the trials themselves (a resumed rerun's wall time is ~0)
        summary["trials_compute_s"] = {
            "plan_s": float(sum(r.get("plan_s_per_trial", 0.0) for r in recs)),
            "sim_s": float(sum(r.get("sim_s_per_trial", 0.0) for r in recs)),
        }
    summary = {"benchmark": name, "git_commit": git_commit(), "dirty_files": dirty_files(), "machine": machine_info(),
               "written": _dt.datetime.now().isoformat(timespec="seconds"), **summary}
    p = pathlib.Path(out) / f"{name}_summary.json"
    with atomic_path(p) as t:  # a reader never sees half a summary
        t.write_text(json.dumps(summary, indent=2, default=_json_default) + "\n")
    return p


def parse_with_out(ap: argparse.ArgumentParser, argv: Sequence[str] | None) -> tuple[argparse.Namespace, pathlib.Path]:
    """Parse an experiment script's ``argv`` and create the folder its ``--out`` option names.

    Args:
      ap: the script's parser (it has an ``--out`` option).
      argv: the arguments (None: ``sys.argv[1:]``).

    Returns:
      ``(args, out)``: the parsed arguments and ``args.out`` as a path, created if missing.

    Example:
      >>> import tempfile
      >>> ap = argparse.ArgumentParser(); _ = ap.add_argument("--out")
      >>> tmp = tempfile.TemporaryDirectory()
      >>> args, out = parse_with_out(ap, ["--out", os.path.join(tmp.name, "a", "b")])
      >>> out.is_dir(), out == pathlib.Path(args.out)
      (True, True)
      >>> tmp.cleanup()
    """
    args = ap.parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    return args, out


def save_figure(fig, path: str | os.PathLike, dpi: int) -> None:
    """Lay out ``fig`` (``tight_layout``), write it atomically to ``path`` and close it.

    Args:
      fig: a matplotlib ``Figure``.
      path: the image file; its suffix picks the format (``.png``).
      dpi: resolution (dots per inch).

    Example:
      >>> import matplotlib; matplotlib.use("Agg")  # no display needed
      >>> import tempfile, matplotlib.pyplot as plt
      >>> fig, _ = plt.subplots()
      >>> tmp = tempfile.TemporaryDirectory()
      >>> save_figure(fig, pathlib.Path(tmp.name) / "f.png", dpi=50)
      >>> os.listdir(tmp.name), plt.fignum_exists(fig.number)  # no temporary file left; closed
      (['f.png'], False)
      >>> tmp.cleanup()
    """
    import matplotlib.pyplot as plt

    fig.tight_layout()
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=dpi, format=pathlib.Path(path).suffix[1:])
    finally:
        plt.close(fig)


def _json_default(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if dataclasses.is_dataclass(o):
        return dataclasses.asdict(o)
    return str(o)


def progress(rate: bool = False):
    """A ``rich`` progress bar (description, bar, k/n, elapsed, remaining) for a run of trials.

    Args:
      rate: also show the task's ``rate`` field after k/n and an "ETA" label before the remaining
        time (the dataset engines' bar; their tasks carry ``rate=...``).

    Example:
      >>> with progress() as prog:
      ...     task = prog.add_task("trials", total=2, visible=False)
      ...     prog.advance(task, 2)
      >>> float(prog.tasks[0].completed)
      2.0
      >>> len(progress(rate=True).columns) - len(progress().columns)  # the rate and the "ETA" label
      2
    """
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    rated = (TextColumn("{task.fields[rate]}"),) if rate else ()
    eta = (TextColumn("ETA"),) if rate else ()
    return Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), *rated, TimeElapsedColumn(),
                    *eta, TimeRemainingColumn(), transient=False)
