"""Dataset storage: the row schema (:data:`FIELDS`), Parquet shards and the code version of a row.

Each shard is one Parquet file (``shard-00000.parquet``, schema :func:`arrow_schema`, version
:data:`SCHEMA_VERSION`) written atomically (temporary file, then ``os.replace``; mode 0644);
:func:`read_dataset` reads a folder's shards back as one table.

Example:
  >>> [name for name, _, _ in FIELDS][:3], SHARD_GLOB
  (['schema_version', 'code_version', 'unit_id'], 'shard-*.parquet')
"""

from __future__ import annotations

import os
import pathlib
from typing import Sequence

SCHEMA_VERSION = 2
"""Version of :data:`FIELDS`; a change of a field's meaning or type increments it."""
SHARD_GLOB = "shard-*.parquet"


FIELDS: tuple[tuple[str, str, str], ...] = (
    ("schema_version", "int32", "SCHEMA_VERSION of the row"),
    ("code_version", "string", "scoopjax version and git commit that made the row"),
    ("unit_id", "string", "object/pose/scene_kind/seed"),
    ("shard", "int32", "index of the shard file"),
    ("object_id", "string", "built-in object name or mesh file stem"),
    ("mesh_sha256", "string", "SHA-256 of the mesh file (built-ins: of its vertices and faces)"),
    ("pose", "string", "rest pose name"),
    ("yaw_rad", "float64", "extra rotation of the object about world +z, rad"),
    ("yaw_deg", "float64", "the same in degrees"),
    ("scene_kind", "string", "table, wall, object or box"),
    ("seed", "int64", "seed of the unit (with the unit's name it fixes every random draw)"),
    ("perception", "string", "segment or none"),
    ("status", "string", "ok (executed), planned (no simulation asked), no_grasp, perception_failed, sim_rejected or error"),
    ("failure_reason", "string", "why the unit has no successful execution ('' on sim success)"),
    ("object_points", "int32", "points of the object cloud given to the planner"),
    ("candidate_kinds", "list<string>", "kinds of the candidate planes, in planning order"),
    ("candidate_fitness", "list<float64>", "best fitness on each candidate plane"),
    ("plane_kind", "string", "kind of the chosen sliding plane (segmentation kind or true plane name)"),
    ("plane_true", "string", "the scene surface the chosen plane matched ('' if none)"),
    ("plane_normal", "list<float64>", "(3,) chosen plane's unit normal, world, toward the object"),
    ("plane_offset_m", "float64", "n·p on the chosen plane, m"),
    ("x", "list<float64>", "(5,) [θR, θL, d, γ, α] in rad, rad, m, rad, rad"),
    ("theta_r_deg", "float64", "θR, degrees"), ("theta_l_deg", "float64", "θL, degrees"),
    ("d_mm", "float64", "d, millimetres"), ("gamma_deg", "float64", "γ, degrees"),
    ("alpha_deg", "float64", "α, degrees"),
    ("fitness", "float64", "fo1 or fo2 at x"), ("gii", "float64", "Grasp Isotropy Index at x"),
    ("area_ratio", "float64", "A_scoop / A_tot at x"), ("feasible", "bool", "open hand reaches the pose"),
    ("grasp_found", "bool", "feasible, fitness > 0 and a finger contact"),
    ("no_grasp_reason", "string", "planner's reason when grasp_found is false"),
    ("contact_kinds", "list<string>", "existing contacts (finger_r1 … finger_l4, support, palm)"),
    ("contact_points_m", "list<float64>", "(C·3,) their world positions, m, row-major"),
    ("T_world_hand", "list<float64>", "(16,) pre-grasp pose of H in the world, row-major, m"),
    ("generations", "int32", "GA generations run"), ("evaluations", "int32", "fitness evaluations"),
    ("verify_candidates", "int32", "K distinct candidates simulated on the cloud model before execution (0: off)"),
    ("verify_perturbations", "int32", "M object-pose perturbations per verified candidate"),
    ("verify_successes", "list<int32>", "each candidate's successes out of M on the cloud model, in the search's rank order"),
    ("verify_chosen", "int32", "rank of the executed candidate (null without verification)"),
    ("verified", "bool", "the executed candidate lifted the cloud model at least once (null without verification)"),
    ("sim_executed", "bool", "the plan was executed in C MuJoCo"),
    ("sim_success", "bool", "lifted and held (null when not executed)"),
    ("sim_reason", "string", "simulator's failure reason"),
    ("sim_lift_mm", "float64", "object rise, mm (null when not executed)"),
    ("sim_slip_mm", "float64", "object motion in the hand after the lift, mm (null when not executed)"),
    ("sim_events", "list<string>", "first contact and phase events, in time order"),
    ("render_s", "float64", "seconds: scene and rendered view"), ("segment_s", "float64", "seconds: segmentation"),
    ("plan_s", "float64", "seconds: planning, all candidate planes"),
    ("verify_s", "float64", "seconds: verification (its search, cloud model and K × M rollouts)"),
    ("sim_s", "float64", "seconds: execution"),
    ("total_s", "float64", "seconds: the whole unit"),
)
"""The row schema: (name, Arrow type, meaning). SI fields carry their unit in the text; degree and
millimetre fields say so in their names."""


def arrow_schema():
    """The Parquet schema of :data:`FIELDS` (needs ``pyarrow``; ``pip install scoopjax[dataset]``).

    Example:
      >>> s = arrow_schema()
      >>> s.field("x").type, s.metadata[b"scoopjax.schema_version"]
      (ListType(list<item: double>), b'2')
    """
    import pyarrow as pa

    prim = {"int32": pa.int32(), "int64": pa.int64(), "float64": pa.float64(), "bool": pa.bool_(),
            "string": pa.string()}
    fields = []
    for name, typ, doc in FIELDS:
        t = pa.list_(prim[typ[5:-1]]) if typ.startswith("list<") else prim[typ]
        fields.append(pa.field(name, t, metadata={"doc": doc}))
    return pa.schema(fields, metadata={"scoopjax.schema_version": str(SCHEMA_VERSION)})


def atomic_write(path: pathlib.Path, write) -> None:
    """Write ``path`` atomically: ``write(tmp)`` fills a temporary file that then replaces it.

    Args:
      path: the file to (re)write.
      write: called with the temporary file's path.

    Example:
      >>> import tempfile
      >>> with tempfile.TemporaryDirectory() as tmp:
      ...     p = pathlib.Path(tmp) / "a.txt"
      ...     atomic_write(p, lambda t: t.write_text("hi"))
      ...     p.read_text()
      'hi'
    """
    from scoopjax import io

    with io.atomic_path(path) as tmp:
        write(tmp)


def write_shard(out: pathlib.Path, index: int, rows: list[dict]) -> pathlib.Path:
    """Write one shard atomically (``shard-IIIII.parquet``, mode 0644) and return its path.

    Example:
      >>> import tempfile, pyarrow.parquet as pq
      >>> with tempfile.TemporaryDirectory() as tmp:
      ...     p = write_shard(pathlib.Path(tmp), 3, [])
      ...     p.name, pq.read_metadata(p).num_rows, oct(p.stat().st_mode & 0o777)
      ('shard-00003.parquet', 0, '0o644')
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = pathlib.Path(out) / f"shard-{index:05d}.parquet"
    table = pa.Table.from_pylist(rows, schema=arrow_schema())
    atomic_write(path, lambda p: pq.write_table(table, p))
    return path


def shard_done(path: pathlib.Path, n_rows: int) -> bool:
    """Whether ``path`` is a finished shard: ``n_rows`` rows of this :data:`SCHEMA_VERSION`.

    Example:
      >>> import tempfile
      >>> with tempfile.TemporaryDirectory() as tmp:
      ...     p = write_shard(pathlib.Path(tmp), 0, [])
      ...     shard_done(p, 0), shard_done(p, 1), shard_done(pathlib.Path(tmp) / "none.parquet", 0)
      (True, False, False)
    """
    import pyarrow.parquet as pq

    try:
        md = pq.read_metadata(path)
        return md.num_rows == n_rows and md.schema.to_arrow_schema().metadata.get(
            b"scoopjax.schema_version") == str(SCHEMA_VERSION).encode()
    except Exception:  # noqa: BLE001 - missing or unreadable: not done
        return False


def read_dataset(out: str | os.PathLike, columns: Sequence[str] | None = None):
    """All shards of a dataset folder as one ``pyarrow.Table`` (rows in unit order; all or some columns).

    Example:
      >>> import tempfile
      >>> with tempfile.TemporaryDirectory() as tmp:
      ...     _ = write_shard(pathlib.Path(tmp), 0, [])
      ...     read_dataset(tmp).num_rows
      0
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    files = sorted(pathlib.Path(out).glob(SHARD_GLOB))
    if not files:
        t = arrow_schema().empty_table()
        return t.select(list(columns)) if columns else t
    return pa.concat_tables([pq.read_table(f, columns=columns) for f in files])


def code_version() -> str:
    """``scoopjax`` version and the git commit of its checkout (``+dirty`` if modified).

    Example:
      >>> code_version().startswith("scoopjax ")
      True
    """
    import subprocess

    import scoopjax

    here = pathlib.Path(scoopjax.__file__).resolve().parent  # the whole package's files decide +dirty
    try:
        c = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], cwd=here, capture_output=True, text=True,
                           timeout=10, check=True).stdout.strip()
        d = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--", "."], cwd=here,
                           capture_output=True, text=True, timeout=10).stdout.strip()
        return f"scoopjax {scoopjax.__version__} {c}{'+dirty' if d else ''}"
    except Exception:  # noqa: BLE001 - not a git checkout (an installed wheel)
        return f"scoopjax {scoopjax.__version__}"
