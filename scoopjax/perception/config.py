"""Settings of the scene segmentation, grouped by the stage that reads them.

``SegmentConfig`` is what a caller passes to ``scoopjax.perception.segment.segment``. Its own
fields are the ones a user changes for a capture (the sensor's depth noise and the working
resolution); the tolerances of each stage sit in one sub-config each, changed by whoever works on
that stage:

* ``planes``: :class:`PlaneConfig`, step 1 (RANSAC planes, their inlier bands, patches);
* ``clusters``: :class:`ClusterConfig`, steps 2–3 (clusters, patches, object faces);
* ``target``: :class:`TargetConfig`, step 2 (which cluster can be the target);
* ``edges``: :class:`EdgeConfig`, step 4 (the target's foot and layers);
* ``contact``: :class:`ContactConfig`, step 5 (contact evidence and plane kinds);
* ``hidden_side``: :class:`HiddenSideConfig`, step 5 (circles completing the target's back).

The steps are those of ``scoopjax.perception.segment``. The segmentation's plane threshold, for
one, is ``PlaneConfig.k_sigma`` (in this file), set by ``SegmentConfig(planes=PlaneConfig(k_sigma=2.5))``. Every class is a frozen dataclass (hashable,
compared by value); ``dataclasses.replace`` changes one field. Lengths are metres, angles degrees
(named ``_deg``), fractions of a count in [0, 1]; σ(r) = ``sigma_1m`` · r² is the depth noise at
distance r (m) from the viewpoint. This module holds no logic and imports nothing from the project.

Example:
  >>> from scoopjax.perception.config import PlaneConfig, SegmentConfig
  >>> cfg = SegmentConfig(noise="kinect_v2", planes=PlaneConfig(k_sigma=2.5))
  >>> cfg.planes.k_sigma, cfg.planes.min_thr, cfg.clusters.cluster_tol
  (2.5, 0.001, 0.012)
"""

from __future__ import annotations

import dataclasses

from scoopjax.model.config import ModelConfig


@dataclasses.dataclass(frozen=True)
class PlaneConfig:
    """Step 1: the planes, found by sequential RANSAC and split into connected patches.

    Example:
      >>> PlaneConfig().k_sigma, PlaneConfig(max_planes=4).max_planes
      (3.0, 4)
    """

    k_sigma: float = 3.0
    """Plane inliers lie within k_sigma · σ(r) (+ ``min_thr``) of the plane (a multiple of σ): the
    segmentation's plane threshold."""
    min_thr: float = 0.001
    """Floor added to every inlier threshold, metres (model error of a real surface)."""
    max_planes: int = 8
    """At most this many RANSAC planes (count)."""
    min_plane_fraction: float = 0.01
    """A plane needs at least this fraction of the valid points..."""
    min_plane_points: int = 150
    """...and at least this many points (count)."""
    ransac_hypotheses: int = 256
    """Planes through random point triples scored per RANSAC round (count)."""
    ransac_sample: int = 4096
    """Points of the random subsample the hypotheses are scored on (count)."""
    max_rms_sigma: float = 1.6
    """A plane's inlier residuals must have an RMS below this many σ(r): a curved surface that fits
    inside the inlier band has residuals spread over the whole band (RMS ≈ 2σ)."""
    edge_share: float = 0.9
    """A plane patch with at least this share (fraction) of its points also in another plane's
    inlier band is the strip where that plane's surface crosses its band, and goes to that plane
    (the rest: the few points the noise pushes past ``k_sigma``)."""


@dataclasses.dataclass(frozen=True)
class ClusterConfig:
    """Steps 2–3: Euclidean clusters and patches, and the faces that join into one object.

    Example:
      >>> ClusterConfig().cluster_tol, ClusterConfig().min_cluster_points
      (0.012, 20)
    """

    cluster_tol: float = 0.012
    """Neighbouring points closer than this (m) belong to the same cluster or patch; a pixel of a
    downsampled image takes its block sample's labels within it."""
    min_cluster_points: int = 20
    """Clusters (and plane patches) with fewer points (count) are discarded (patches return to the pool)."""
    behind_tol: float = 0.004
    """Two touching pieces are faces of one object when the median signed distance of one's
    points (within ``face_radius`` of the other) to the other's plane is below −behind_tol (m)."""
    face_radius: float = 0.03
    """Radius (m) of the neighbourhood used to test whether one piece lies behind another."""
    min_patch_fraction: float = 0.002
    """Plane patches smaller than this fraction of the valid points are not object-face candidates."""
    merge_tol: float = 0.02
    """Off-plane clusters this close (m) to the target join it (one object split by the clustering)."""


@dataclasses.dataclass(frozen=True)
class TargetConfig:
    """Step 2: which object cluster can be the target.

    Example:
      >>> TargetConfig().max_object_extent
      0.35
    """

    min_object_fraction: float = 0.005
    """The default target (no point, pixel or id given) is the object cluster nearest the optical
    axis among those with at least this fraction of the valid points (at the working resolution;
    350 of a 320 × 240 working image's ~70 000: a 66 mm can 0.8 m away covers ~950)..."""
    min_object_extent: float = 0.02
    """...and at least this largest extent (m): smaller pieces are fragments (a dark object's
    returns, a rim), not objects."""
    max_object_extent: float = 0.35
    """The target's largest principal extent is at most this (m; the paper's objects are ≤ 0.25 m);
    circles completing its hidden side have a radius below half of it."""


@dataclasses.dataclass(frozen=True)
class EdgeConfig:
    """Step 4: plane points that are the target's (its foot on the support, its inner layers).

    Example:
      >>> EdgeConfig().band, EdgeConfig(band=0.0).band  # band 0 turns the foot test off
      (0.012, 0.0)
    """

    band: float = 0.012
    """Plane points within this (m) of the target are tested against the target's local surface:
    those nearer to it than to their plane are the target's (the foot of an object on its
    support); 0 turns the test off."""
    foot_k_sigma: float = 1.0
    """...when they are at least this many σ(r) off their plane (closer ones stay the plane's)..."""
    band_k_sigma: float = 2.0
    """...and those farther than this many σ(r) from their plane are the target's in any case."""
    foot_neighbours: int = 16
    """Target points (count) the local surface of that test is fitted to..."""
    foot_flatness: float = 0.04
    """...a plane, used only where it fits: surface variation λ₀ / (λ₀ + λ₁ + λ₂) of the neighbours'
    covariance (dimensionless) below this (a flat face, not a thin curved tube)."""
    footprint_cell: float = 0.004
    """Cell (m) of the raster of the target's footprint on a plane (its projection along the normal)."""
    layer_tol: float = 0.0015
    """Plane points inside the target's footprint whose connected group lies on average this far
    (m) in front of the plane are a layer of the target (a mug's inner bottom, its inner back
    wall). Step 5 uses it as the height step below which an up-facing plane is under another."""


@dataclasses.dataclass(frozen=True)
class ContactConfig:
    """Step 5: which planes the target touches, and what each plane is.

    Example:
      >>> ContactConfig().contact_tol, ContactConfig(contact_tol=0.02).contact_tol
      (0.03, 0.02)
    """

    contact_tol: float = ModelConfig.hidden_contact_tol
    """Target points within this (m) of a plane are contact evidence; the target touches a plane
    whose robust gap is below it (the real contact is usually hidden from the camera; the planning
    model's ``ModelConfig.hidden_contact_tol``). A target
    point given to ``segment`` must lie within ``cluster_tol`` + this of the cloud."""
    support_radius: float = 0.06
    """Contact evidence must lie within this (m) of one of the plane's own points."""
    min_contact_points: int = 5
    """A candidate needs at least this many contact points (count)."""
    max_penetration: float = 0.01
    """A plane whose robust gap to the target is below −max_penetration (m) cuts through the target
    (a box rim below a tall object's top): the target cannot touch it."""
    min_overlap: float = 0.25
    """A plane the target reaches (robust gap below ``contact_tol``) is touched when at least this
    fraction of the target's footprint on it lies inside the plane's visible extent (a tall box
    against a low box wall, whose contact is behind it)."""
    support_gap: float = 0.05
    """The nearest up-facing plane below the target, under its footprint, is its support when the
    target's robust gap to it is below this (m; its resting contact is usually hidden)."""
    up_angle_deg: float = 20.0
    """Planes within this angle (degrees) of ``up`` face up (supports); within it of horizontal, vertical."""
    wall_min_extent: float = 0.3
    """A vertical plane whose visible extent reaches this (m) is a wall; a smaller one an object face."""


@dataclasses.dataclass(frozen=True)
class HiddenSideConfig:
    """Step 5: circles fitted to slices of the target across ``up`` complete its unseen back.

    Example:
      >>> HiddenSideConfig().slice_height, HiddenSideConfig().circle_min_arc_deg
      (0.006, 120.0)
    """

    slice_height: float = 0.006
    """Thickness (m) of the slices across ``up`` in which the target's hidden back is completed."""
    circle_min_points: int = 15
    """A slice needs this many points (count) for a circle fit."""
    circle_tol: float = 0.004
    """Slice points within this (m) of the fitted circle are its inliers."""
    circle_rms: float = 0.0025
    """A slice's circle is kept when the RMS distance (m) of its inliers is below this..."""
    circle_min_inliers: float = 0.85
    """...when at least this fraction of its points are inliers..."""
    circle_min_arc_deg: float = 120.0
    """...and when they cover at least this much of the circle (degrees, counted in 10° bins)."""


@dataclasses.dataclass(frozen=True)
class SegmentConfig:
    """Settings of ``scoopjax.perception.segment.segment``: the sensor's, and one group per stage.

    Example:
      >>> cfg = SegmentConfig(sigma_1m=0.002, contact=ContactConfig(contact_tol=0.02))
      >>> cfg.contact.contact_tol, SegmentConfig().contact.contact_tol, cfg.planes == PlaneConfig()
      (0.02, 0.03, True)
    """

    sigma_1m: float | None = None
    """Depth noise at 1 m (m); inlier thresholds scale with σ(r) = sigma_1m · r² (r in m). None
    (the default): the named ``noise`` preset's, else measured on the capture
    (``scoopjax.perception.noise.estimate_sigma_1m``)."""
    noise: str | None = None
    """A named sensor (``scoopjax.perception.noise.PRESETS``: kinect_v1, kinect_v2, azure_kinect,
    realsense_d435, realsense_d415) whose published figures set ``sigma_1m`` when it is None."""
    max_pixels: int = 80_000
    """An organised cloud with more pixels (count) is segmented on every s-th row and column (s
    the smallest integer that brings it under this), and the labels carried back to every pixel
    whose point lies within ``clusters.cluster_tol`` of its block's sample: a 640 × 480 image at
    320 × 240, the resolution the synthetic tests hold the recall and precision at."""
    planes: PlaneConfig = dataclasses.field(default_factory=PlaneConfig)
    """Step 1: RANSAC planes (the plane threshold ``planes.k_sigma``)."""
    clusters: ClusterConfig = dataclasses.field(default_factory=ClusterConfig)
    """Steps 2–3: clusters, patches and object faces."""
    target: TargetConfig = dataclasses.field(default_factory=TargetConfig)
    """Step 2: the sizes an object cluster needs to be the target."""
    edges: EdgeConfig = dataclasses.field(default_factory=EdgeConfig)
    """Step 4: the target's foot and layers."""
    contact: ContactConfig = dataclasses.field(default_factory=ContactConfig)
    """Step 5: contact evidence and plane kinds."""
    hidden_side: HiddenSideConfig = dataclasses.field(default_factory=HiddenSideConfig)
    """Step 5: the target's completed back."""
