"""Data types of the scene segmentation's results: a detected plane, an object cluster, the result.

``Plane``, ``ObjectCluster`` and ``Segmentation`` are what ``scoopjax.perception.segment`` returns
(host-side numpy, frozen); its settings are ``scoopjax.perception.config``'s. This module holds no
logic and imports nothing from the project, so the segmentation stages
(``scoopjax.perception.planes``, ``scoopjax.perception.cluster``,
``scoopjax.perception.plane_evidence``) and ``scoopjax.perception.segment`` can all build on it.

Frames and units: the input cloud's frame, metres.

Example:
  >>> from scoopjax.perception.types import ObjectCluster
  >>> ObjectCluster(0, 350, np.zeros(3), 0.07).extent
  0.07
"""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True, eq=False)
class Plane:
    """A detected plane: points x on it satisfy normal · x = offset.

    ``scoopjax.perception.segment`` finds them in a scene cloud (its module example).

    Example:
      >>> table = Plane(np.array([0.0, 0.0, 1.0]), 0.0, n_points=5000, contact_points=40, gap=0.001, touches=True,
      ...               kind="table", evidence="visible")
      >>> float(table.normal @ np.array([0.3, -0.1, 0.0]) - table.offset)  # a point on the table
      0.0
    """

    normal: np.ndarray
    """(3,) unit normal (input frame), pointing toward the viewpoint: out of the surface."""
    offset: float
    """normal · x on the plane, metres."""
    n_points: int
    """Number of input points assigned to the plane."""
    contact_points: int
    """Target points within ``contact.contact_tol`` of the plane and near its patch."""
    gap: float
    """Robust (2nd percentile) signed distance of the target's points to the plane, metres."""
    touches: bool
    """Whether the target touches the plane (a candidate sliding plane)."""
    kind: str = "other"
    """What the plane is: "table", "floor", "wall", "box_wall", "box_floor", "object_face" or "other"
    (from its normal against ``up`` and its role in the scene; see ``scoopjax.perception.segment``)."""
    evidence: str = ""
    """Why it touches: "visible" (target points near the plane's own points), "support" (the
    nearest up-facing plane under the target), "hidden side" (the target's completed back),
    "extent" (the target reaches the plane in front of its visible extent), or ""."""
    hidden_contact_points: int = 0
    """Points of the target's completed hidden side within ``contact.contact_tol`` of the plane, inside
    the plane's visible extent."""


@dataclasses.dataclass(frozen=True, eq=False)
class ObjectCluster:
    """One object cluster of a segmentation (a group of off-plane clusters and object faces).

    Example:
      >>> ObjectCluster(0, 120, np.zeros(3), 0.08).n_points
      120
    """

    id: int
    """Its id (0 the largest)."""
    n_points: int
    """Its number of input points."""
    centroid: np.ndarray
    """(3,) mean of its points (m, input frame)."""
    extent: float
    """Its largest principal extent, 1st to 99th percentile (m)."""


@dataclasses.dataclass(frozen=True, eq=False)
class Segmentation:
    """What segmentation finds in a scene cloud: its planes, the target object's points and the
    candidate sliding planes. Masks follow the input's point order flattened to (N,).

    ``scoopjax.perception.segment.segment_scene`` makes one from a scene cloud (its module example).

    Example:
      >>> seg = Segmentation((), plane_index=np.full(4, -1), object_mask=np.array([True, True, False, False]),
      ...                    cluster_index=np.array([0, 0, 1, -1]), object_cloud=np.zeros((2, 3)), viewpoint=np.zeros(3))
      >>> seg.object_mask.shape, int(seg.object_mask.sum()) == len(seg.object_cloud), seg.up.tolist()
      ((4,), True, [0.0, 0.0, 1.0])
    """

    planes: tuple[Plane, ...]
    """All detected planes, in detection order (largest first)."""
    plane_index: np.ndarray
    """(N,) int: index into ``planes`` of each point's plane, −1 for none (or invalid point)."""
    object_mask: np.ndarray
    """(N,) bool: the target object's points."""
    cluster_index: np.ndarray
    """(N,) int: Euclidean cluster of each off-plane point, −1 for none."""
    object_cloud: np.ndarray
    """(M, 3) the target's points, metres, input frame."""
    viewpoint: np.ndarray
    """(3,) camera centre used to orient the normals."""
    up: np.ndarray = dataclasses.field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    """(3,) unit anti-gravity direction used for supports, slices and plane kinds (input frame)."""
    object_index: np.ndarray | None = None
    """(N,) int: the object cluster (:attr:`objects` id) of each point, −1 for none; the target's
    points carry the target's id."""
    objects: tuple = ()
    """Every object cluster found, as :class:`ObjectCluster` (id, size, centroid, extent), ids
    numbered by decreasing size; the target is the one with id :attr:`target_id`."""
    target_id: int = -1
    """Id of the target among :attr:`objects` (−1 when unknown)."""
    sigma_1m: float = float("nan")
    """The depth noise at 1 m the segmentation used (m): given, a preset's or measured."""
    shape: tuple | None = None
    """(H, W) of an organised input, None for an (N, 3) one."""

    def mask_of(self, object_id: int) -> np.ndarray:
        """(N,) bool mask of object cluster ``object_id``.

        Raises:
          ValueError: no such id.

        Example:
          >>> seg = Segmentation((), np.full(3, -1), np.array([True, False, False]), np.full(3, -1),
          ...                    np.zeros((1, 3)), np.zeros(3), object_index=np.array([0, 1, -1]),
          ...                    objects=(ObjectCluster(0, 1, np.zeros(3), 0.0), ObjectCluster(1, 1, np.zeros(3), 0.0)))
          >>> seg.mask_of(1).tolist()
          [False, True, False]
        """
        if self.object_index is None or not 0 <= int(object_id) < len(self.objects):
            raise ValueError(f"--target-id {object_id}: no object cluster {object_id}; the scene has "
                             f"{len(self.objects)} (ids 0..{len(self.objects) - 1})")
        return self.object_index == int(object_id)

    @property
    def candidates(self) -> tuple[Plane, ...]:
        """The planes the object touches, most contact evidence first.

        Example:
          >>> up, side = np.array([0.0, 0.0, 1.0]), np.array([0.0, -1.0, 0.0])
          >>> planes = (Plane(up, 0.0, 5000, 40, 0.001, True, "table"), Plane(side, -0.2, 900, 0, 0.3, False, "wall"),
          ...           Plane(side, -0.05, 2000, 120, 0.002, True, "box_wall"))
          >>> seg = Segmentation(planes, np.full(1, -1), np.ones(1, bool), np.full(1, -1), np.zeros((1, 3)), np.zeros(3))
          >>> [p.kind for p in seg.candidates]  # touched, most contact points first
          ['box_wall', 'table']
        """
        return tuple(sorted((p for p in self.planes if p.touches), key=lambda p: -p.contact_points))
