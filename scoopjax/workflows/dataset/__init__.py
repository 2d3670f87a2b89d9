"""Scoop-grasp datasets: objects × rest poses × scenes × seeds, planned, executed, stored as Parquet.

``scoopjax dataset SOURCE --out DIR`` (``python -m scoopjax.cli dataset``; :mod:`scoopjax.cli.dataset`)
or :func:`run` labels every **work unit** (:class:`Unit`: an object, one of its rest poses, a scene
kind — ``table``, ``wall``, ``object`` (against the standing cracker box), ``box`` (inside the open
box) — and a seed) with one row of :data:`FIELDS`: the scene and its rendered view, (its
segmentation,) the plans and the execution of the best one in C MuJoCo, under the settings of a
:class:`JobConfig`. The modules:

* :mod:`~scoopjax.workflows.dataset.units`: the objects (built-in names or a folder of meshes), the
  units, their scenes;
* :mod:`~scoopjax.workflows.dataset.config`: :class:`JobConfig`, the settings of every unit;
* :mod:`~scoopjax.workflows.dataset.label`: :func:`run_unit`, one unit's row;
* :mod:`~scoopjax.workflows.dataset.worker`: a worker process's setup and one shard's rows;
* :mod:`~scoopjax.workflows.dataset.engines`: :func:`run` on this process, local processes or
  Ray; signals and progress;
* :mod:`~scoopjax.workflows.dataset.storage`: the schema (:data:`SCHEMA_VERSION`), the Parquet
  shards and :func:`read_dataset`.

Units are grouped into shards of ``shard_size``; each shard is one Parquet file written atomically,
with a JSON ``manifest.json`` beside; a rerun with the same settings skips the shards already on
disk, so an interrupted run loses at most the shards in flight and never duplicates a row.
Results do not depend on the engine: every unit's randomness comes from its own key.

Example:
  >>> units = list_units(["apple"], kinds=("table", "wall"), seeds=2)
  >>> [u.id for u in units]
  ['apple/default/table/0', 'apple/default/table/1', 'apple/default/wall/0', 'apple/default/wall/1']
"""

from scoopjax.workflows.dataset.config import JobConfig
from scoopjax.workflows.dataset.engines import (
    RAY_LOCAL_NOTE,
    RAY_NOTE,
    Stopped,
    default_cache_dir,
    is_local_address,
    run,
)
from scoopjax.workflows.dataset.label import N_OBSTACLES, match_true_plane, run_unit
from scoopjax.workflows.dataset.storage import (
    FIELDS,
    SCHEMA_VERSION,
    SHARD_GLOB,
    arrow_schema,
    code_version,
    read_dataset,
    write_shard,
)
from scoopjax.workflows.dataset.units import (
    DEFAULT_DENSITY,
    MESH_SUFFIXES,
    SCENE_KINDS,
    Unit,
    builtin_sha256,
    list_units,
    load_mesh_object,
    load_source,
    scene_spec,
    sim_scene,
)
from scoopjax.workflows.dataset.worker import run_shard, setup_worker

__all__ = [
    "DEFAULT_DENSITY", "FIELDS", "MESH_SUFFIXES", "N_OBSTACLES", "RAY_LOCAL_NOTE", "RAY_NOTE", "SCENE_KINDS",
    "SCHEMA_VERSION", "SHARD_GLOB", "JobConfig", "Stopped", "Unit", "arrow_schema", "builtin_sha256", "code_version",
    "default_cache_dir", "is_local_address", "list_units", "load_mesh_object", "load_source", "match_true_plane",
    "read_dataset", "run", "run_shard", "run_unit", "scene_spec", "setup_worker", "sim_scene", "write_shard",
]
