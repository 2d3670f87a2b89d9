"""Data types of the scene segmentation: its tolerances, a detected plane, the result.

``SegmentConfig`` is the static configuration every stage of ``scoopjax.perception.segment`` reads;
``Plane`` and ``Segmentation`` are its results (host-side numpy, frozen). This module holds no logic and
imports nothing from the project, so the segmentation stages (``scoopjax.perception.planes``,
``scoopjax.perception.cluster``, ``scoopjax.perception.plane_evidence``) and ``scoopjax.perception.segment`` can all build on it.

Frames and units: the input cloud's frame, metres.

Example:
  >>> from scoopjax.perception.types import SegmentConfig
  >>> SegmentConfig().cluster_tol
  0.012
"""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class SegmentConfig:
    """Tolerances of ``scoopjax.perception.segment.segment`` (metres unless stated).

    Example:
      >>> cfg = SegmentConfig(contact_tol=0.02)
      >>> cfg.contact_tol, SegmentConfig().contact_tol
      (0.02, 0.03)
    """

    sigma_1m: float | None = None
    """Depth noise at 1 m (m); inlier thresholds scale with σ(r) = sigma_1m · r². None (the default):
    the named ``noise`` preset's, else measured on the capture
    (``scoopjax.perception.noise.estimate_sigma_1m``)."""
    noise: str | None = None
    """A named sensor (``scoopjax.perception.noise.PRESETS``: kinect_v1, kinect_v2, azure_kinect,
    realsense_d435, realsense_d415) whose published figures set ``sigma_1m`` when it is None."""
    max_pixels: int = 80_000
    """An organised cloud with more pixels is segmented on every s-th row and column (s the
    smallest integer that brings it under this), and the labels carried back to every pixel whose
    point lies within ``cluster_tol`` of its block's sample: a 640 × 480 image at 320 × 240, the
    resolution the synthetic tests hold the recall and precision at."""
    min_object_fraction: float = 0.005
    """The default target (no point, pixel or id given) is the object cluster nearest the optical
    axis among those with at least this fraction of the valid points (at the working resolution;
    350 of a 320 × 240 working image's ~70 000: a 66 mm can 0.8 m away covers ~950)..."""
    min_object_extent: float = 0.02
    """...and at least this largest extent (m): smaller pieces are fragments (a dark object's
    returns, a rim), not objects."""
    k_sigma: float = 3.0
    """Plane inliers lie within k_sigma · σ(r) (+ ``min_thr``) of the plane."""
    min_thr: float = 0.001
    """Floor added to every inlier threshold (model error of a real surface)."""
    max_planes: int = 8
    """At most this many RANSAC planes."""
    min_plane_fraction: float = 0.01
    """A plane needs at least this fraction of the valid points..."""
    min_plane_points: int = 150
    """...and at least this many points."""
    ransac_hypotheses: int = 256
    ransac_sample: int = 4096
    """Points of the random subsample the hypotheses are scored on."""
    edge_share: float = 0.9
    """A plane patch with at least this share of its points also in another plane's inlier band is
    the strip where that plane's surface crosses its band, and goes to that plane (the rest: the
    few points the noise pushes past ``k_sigma``)."""
    cluster_tol: float = 0.012
    """Neighbouring points closer than this belong to the same cluster or patch."""
    min_cluster_points: int = 20
    """Clusters (and plane patches) with fewer points are discarded (patches return to the pool)."""
    behind_tol: float = 0.004
    """Two touching pieces are faces of one object when the median signed distance of one's
    points (within ``face_radius`` of the other) to the other's plane is below −behind_tol."""
    face_radius: float = 0.03
    """Radius of the neighbourhood used to test whether one piece lies behind another."""
    min_patch_fraction: float = 0.002
    """Plane patches smaller than this fraction of the valid points are not object-face candidates."""
    max_rms_sigma: float = 1.6
    """A plane's inlier residuals must have an RMS below this many σ: a curved surface that fits
    inside the inlier band has residuals spread over the whole band (RMS ≈ 2σ)."""
    merge_tol: float = 0.02
    """Off-plane clusters this close to the target join it (one object split by the clustering)."""
    max_object_extent: float = 0.35
    """The target's largest principal extent is at most this (the paper's objects are ≤ 0.25 m)."""
    contact_tol: float = 0.03
    """Target points within this of a plane are contact evidence; the target touches a plane
    whose robust gap is below it (the real contact is usually hidden from the camera)."""
    support_radius: float = 0.06
    """Contact evidence must lie within this of one of the plane's own points."""
    min_contact_points: int = 5
    """A candidate needs at least this many contact points."""
    band: float = 0.012
    """Plane points within this of the target are tested against the target's local surface: those
    nearer to it than to their plane are the target's (the foot of an object on its support)."""
    foot_k_sigma: float = 1.0
    """...when they are at least this many σ(r) off their plane (closer ones stay the plane's)..."""
    band_k_sigma: float = 2.0
    """...and those farther than this many σ(r) from their plane are the target's in any case."""
    foot_neighbours: int = 16
    """Target points the local surface of that test is fitted to..."""
    foot_flatness: float = 0.04
    """...a plane, used only where it fits: surface variation λ₀ / (λ₀ + λ₁ + λ₂) of the neighbours'
    covariance below this (a flat face, not a thin curved tube)."""
    footprint_cell: float = 0.004
    """Cell of the raster of the target's footprint on a plane (its projection along the normal)."""
    layer_tol: float = 0.0015
    """Plane points inside the target's footprint whose connected group lies on average this far in
    front of the plane are a layer of the target (a mug's inner bottom, its inner back wall)."""
    max_penetration: float = 0.01
    """A plane whose robust gap to the target is below −max_penetration cuts through the target
    (a box rim below a tall object's top): the target cannot touch it."""
    up_angle_deg: float = 20.0
    """Planes within this angle of ``up`` face up (supports); within it of horizontal, vertical."""
    support_gap: float = 0.05
    """The nearest up-facing plane below the target, under its footprint, is its support when the
    target's robust gap to it is below this (its resting contact is usually hidden)."""
    slice_height: float = 0.006
    """Thickness of the slices across ``up`` in which the target's hidden back is completed."""
    circle_min_points: int = 15
    """A slice needs this many points for a circle fit."""
    circle_tol: float = 0.004
    """Slice points within this of the fitted circle are its inliers, metres."""
    circle_rms: float = 0.0025
    """A slice's circle is kept when the RMS distance of its inliers is below this..."""
    circle_min_inliers: float = 0.85
    """...when at least this fraction of its points are inliers..."""
    circle_min_arc_deg: float = 120.0
    """...and when they cover at least this much of the circle (10° bins)."""
    min_overlap: float = 0.25
    """A plane the target reaches (robust gap below ``contact_tol``) is touched when at least this
    fraction of the target's footprint on it lies inside the plane's visible extent (a tall box
    against a low box wall, whose contact is behind it)."""
    wall_min_extent: float = 0.3
    """A vertical plane whose visible extent reaches this is a wall; a smaller one an object face."""


@dataclasses.dataclass(frozen=True, eq=False)
class Plane:
    """A detected plane: points x on it satisfy normal · x = offset.

    Example:
      >>> import jax
      >>> from scoopjax.data import synthetic as scene
      >>> from scoopjax.perception import segment
      >>> spec = scene.wall_scene("pasta_pack")
      >>> c = scene.render(jax.random.key(0), spec, spec.camera(160, 120))
      >>> table = segment.segment_scene(c).planes[0]
      >>> table.kind, table.touches, table.evidence, [round(float(v), 2) + 0.0 for v in table.normal]
      ('table', True, 'visible', [0.0, 0.0, 1.0])
    """

    normal: np.ndarray
    """(3,) unit normal (input frame), pointing toward the viewpoint: out of the surface."""
    offset: float
    """normal · x on the plane, metres."""
    n_points: int
    """Number of input points assigned to the plane."""
    contact_points: int
    """Target points within ``contact_tol`` of the plane and near its patch."""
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
    """Points of the target's completed hidden side within ``contact_tol`` of the plane, inside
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

    Example:
      >>> import jax
      >>> from scoopjax.data import synthetic as scene
      >>> from scoopjax.perception import segment
      >>> spec = scene.wall_scene("pasta_pack")
      >>> c = scene.render(jax.random.key(0), spec, spec.camera(160, 120))
      >>> seg = segment.segment_scene(c)
      >>> seg.object_mask.shape, int(seg.object_mask.sum()) == len(seg.object_cloud)
      ((19200,), True)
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
          >>> import jax
          >>> from scoopjax.data import synthetic as scene
          >>> from scoopjax.perception import segment
          >>> spec = scene.wall_scene("pasta_pack")
          >>> c = scene.render(jax.random.key(0), spec, spec.camera(160, 120))
          >>> sorted(p.kind for p in segment.segment_scene(c).candidates)
          ['table', 'wall']
        """
        return tuple(sorted((p for p in self.planes if p.touches), key=lambda p: -p.contact_points))
