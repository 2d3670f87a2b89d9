"""Depth-noise model of the segmentation: named sensor presets, and an estimate from the data itself.

The segmentation's inlier bands scale with σ(r) = ``sigma_1m`` · r² (r the distance from the
camera, m; ``scoopjax.perception.config.SegmentConfig``). Where the caller names a sensor,
``sigma_1m`` comes from that sensor's published axial-error figures (:data:`PRESETS`); where it
names none (the default), :func:`estimate_sigma_1m` measures it on the capture: the robust spread
of the residuals of the dominant plane, divided by r². That spread includes what a per-pixel
model leaves out and a plane fit sees (quantisation, the waviness of stereo depth, a slightly
curved table), which is why real captures need 2–5 × the Kinect-v1 figure the segmentation assumed.

Presets (σ(r) matched to the source at r = 0.8 m, a tabletop distance, then σ ∝ r²):

* ``kinect_v1``: Nguyen, Izadi & Lovell (2012), "Modeling Kinect sensor noise for improved 3D
  reconstruction and tracking": axial σ_z = 1.2 mm + 1.9 mm · (z/m − 0.4)², 1.50 mm at 0.8 m.
* ``kinect_v2``: Fankhauser et al. (2015), "Kinect v2 for mobile robot navigation: evaluation and
  modeling": σ_z = 1.5 − 0.5 z + 0.3 z² mm (z in m, on-axis), 1.29 mm at 0.8 m.
* ``azure_kinect``: Tölgyessy et al. (2021), "Evaluation of the Azure Kinect and its comparison
  to Kinect V1 and Kinect V2": a standard deviation of about 1 mm at 0.8 m in NFOV mode (read from
  their figures; below Kinect v2's), taken as 1.0 mm.
* ``realsense_d435`` / ``realsense_d415``: Intel's depth-RMS formula (Grunnet-Jepsen et al.,
  "Tuning depth cameras for best performance", Intel 2018): RMS = z² · s / (f · B), subpixel
  s = 0.08 px, baseline B = 50 / 55 mm, focal length f = 640 / 940 px at 1280 × 720
  (D435 / D415): 2.5 / 1.55 mm at 1 m.

Frames and units: metres.

Example:
  >>> round(PRESETS["kinect_v1"] * 0.8 ** 2 * 1e3, 2)  # mm at 0.8 m
  1.5
"""

from __future__ import annotations

import numpy as np

from scoopjax.perception.planes import best_triple_plane

PRESETS: dict[str, float] = {
    "kinect_v1": 0.0015 / 0.64,
    "kinect_v2": 0.00129 / 0.64,
    "azure_kinect": 0.0010 / 0.64,
    "realsense_d435": 0.0025,
    "realsense_d415": 0.00155,
}
"""``sigma_1m`` (m at 1 m, σ ∝ r²) of each named sensor; sources in the module docstring."""

MIN_SIGMA_1M = 0.0005
"""Floor of an estimate (m at 1 m): below 0.5 mm at 1 m no consumer depth camera measures, and a
smaller band would cut a real plane into strips."""
MAX_SIGMA_1M = 0.02
"""Ceiling of an estimate (m at 1 m): 2 cm at 1 m is ten times the worst preset; above it the
'dominant plane' is not a plane and the estimate says nothing."""


def preset(name: str) -> float:
    """``sigma_1m`` of a named sensor (:data:`PRESETS`).

    Raises:
      ValueError: an unknown name, listing the known ones.

    Example:
      >>> preset("realsense_d435")
      0.0025
      >>> preset("lidar")
      Traceback (most recent call last):
      ...
      ValueError: noise preset 'lidar' is unknown: use one of azure_kinect, kinect_v1, kinect_v2, realsense_d415, realsense_d435, or leave it unset to estimate it from the capture
    """
    if name not in PRESETS:
        raise ValueError(f"noise preset {name!r} is unknown: use one of {', '.join(sorted(PRESETS))}, "
                         "or leave it unset to estimate it from the capture")
    return PRESETS[name]


def estimate_sigma_1m(rng: np.random.Generator, X: np.ndarray, viewpoint: np.ndarray, *, sample: int = 20_000,
                      hypotheses: int = 200, start: float = 0.003, rounds: int = 3) -> float:
    """``sigma_1m`` measured on a capture: the robust spread of its dominant plane's residuals / r².

    A RANSAC plane with a wide band (3 · ``start`` · r² + 2 mm, at most 1 cm: a far background
    must not win by the thickness of its band) is found on a subsample; σ/r² is 1.4826 × the
    median absolute deviation of the residuals / (r² · |cos θ|) of the points in its band (θ the
    incidence of the ray on the plane: the error is along the ray, as the sensors' figures, the
    presets and ``scoopjax.data.synthetic.DepthNoise`` give it; a residual across the plane is
    |cos θ| of it); the
    band is then narrowed to 3 σ(r) and the estimate repeated (``rounds`` in all), so that points
    of objects standing on the plane leave the band. An estimate at :data:`MAX_SIGMA_1M` is
    reported by ``segment`` as "no plane found". (A cloud with no plane at all gives a number
    too: the spread of whatever slab the band cuts; the segmentation's own tests then decide.) The result is clipped to
    [:data:`MIN_SIGMA_1M`, :data:`MAX_SIGMA_1M`].

    Args:
      rng: the seeded generator.
      X: (K, 3) valid points (m).
      viewpoint: (3,) camera centre (m).
      sample: points the estimate uses (a random subsample).
      hypotheses: RANSAC hypotheses.
      start: the first guess (m at 1 m) that sets the first band.
      rounds: band-narrowing rounds.

    Returns:
      The estimate (m at 1 m).

    Example:
      >>> rng = np.random.default_rng(0)
      >>> xy = rng.uniform(-0.4, 0.4, (20000, 2))
      >>> z = 1.0 + rng.normal(0, 0.003, 20000)  # a plane 1 m away, 3 mm noise
      >>> round(estimate_sigma_1m(rng, np.c_[xy, z], np.zeros(3)) / 0.003, 1)  # σ / r² with r ≈ 1.0-1.1 m
      0.9
    """
    X = np.asarray(X, dtype=float)
    if len(X) < 10:
        return float(np.clip(start, MIN_SIGMA_1M, MAX_SIGMA_1M))
    S = X[rng.choice(len(X), size=min(sample, len(X)), replace=False)]
    r2 = np.sum((S - viewpoint) ** 2, axis=1)
    u = (S - viewpoint) / np.sqrt(np.maximum(r2, 1e-12))[:, None]  # unit rays
    tri = rng.integers(0, len(S), size=(hypotheses, 3))
    thr = np.minimum(3.0 * start * r2 + 0.002, 0.01)  # capped: far background must not win a thick slab
    nk, dk = best_triple_plane(S, tri, thr, min_cross=1e-12)
    s1 = start
    for _ in range(rounds):
        inl = np.abs(S @ nk - dk) < thr
        if inl.sum() < 10:
            break
        Q = S[inl]
        cq = Q.mean(0)
        _, vec = np.linalg.eigh((Q - cq).T @ (Q - cq))
        nk, dk = vec[:, 0], float(vec[:, 0] @ cq)
        # along the ray, as the sensors' figures (and the presets) give it: across a plane seen at
        # incidence θ a ray's error shows as |cos θ| of it
        cos = np.abs(u[inl] @ nk)
        face = cos > 0.4  # rays within 66° of the normal: grazing returns mix the surfaces of a pixel
        if face.sum() < 10:
            break
        res = (Q[face] @ nk - dk) / (r2[inl][face] * cos[face])
        s1 = float(1.4826 * np.median(np.abs(res - np.median(res))))
        s1 = float(np.clip(s1, MIN_SIGMA_1M, MAX_SIGMA_1M))
        thr = np.minimum(3.0 * s1 * r2 * np.maximum(np.abs(u @ nk), 0.2) + 0.001, 0.01)
    return s1
