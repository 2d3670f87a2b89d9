"""Scene segmentation: dominant planes, the object cluster and the candidate sliding planes.

This plays the role of the paper's ORK Tabletop + PCL step (Sec. II-C), on host-side numpy:

1. **Planes**: sequential RANSAC (hypotheses scored in a vectorised batch on a subsample),
   refined by least squares on all inliers; inliers are within ``k_sigma`` depth-noise standard
   deviations (σ(r) = ``sigma_1m`` · r², r the distance from the viewpoint). Each normal is
   oriented toward the viewpoint. Each plane's inliers are split into connected patches; small
   patches go back to the pool.
2. **Clusters**: points on no plane are grouped into Euclidean connected components (neighbours
   on the image grid for an organised cloud, a k-d tree otherwise, joined when closer than
   ``cluster_tol``). The target is the cluster nearest the camera's optical axis, or the one
   nearest a point the caller gives.
3. **Object faces**: a large flat face of the target can pass for a plane. A plane patch that
   touches the target cluster while the rest of the target lies *behind* it (the target's own
   visible face) is given back to the target; a support surface has the target in front.
4. **The target's edges**: points in two planes' bands go to the nearer plane; plane points within
   ``band`` of the target that lie nearer the target's local surface than their plane (the foot of
   a box on the table), and groups of plane points inside the target's footprint that lie on
   average ``layer_tol`` in front of the plane (a mug's inner bottom), are the target's.
5. **Candidates**: every remaining plane is listed with its contact evidence; it is a candidate
   sliding plane when the target touches it: "visible" (target points within ``contact_tol`` of
   it, near its own points), "support" (the nearest up-facing plane under the target: its resting
   contact is usually hidden), "hidden side" (the target's back completed by circles fitted to
   its slices across ``up`` reaches the plane inside its visible extent: a round object's contact
   behind it) or "extent" (the target reaches the plane in front of its visible extent: a tall box
   against a low box wall). A plane that cuts through the target, or an up-facing plane under
   the support, is never touched. Each plane gets a ``kind`` (table, wall, box floor, box wall,
   object face, other) from its normal against ``up`` and its role.

Frames and units: input points in any fixed frame (the scene's world frame for clouds from
``scoopjax.scene``), metres; the viewpoint (camera centre) in the same frame.

Example:
  >>> import jax
  >>> from scoopjax import scene, segment
  >>> spec = scene.table_scene("gelatin_box")
  >>> cloud = scene.render(jax.random.key(0), spec, spec.camera(320, 240))
  >>> seg = segment.segment_scene(cloud)
  >>> [round(float(c), 2) for c in seg.candidates[0].normal]
  [0.0, 0.0, 1.0]
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.sparse as sp
from scipy import ndimage
from scipy.sparse.csgraph import connected_components
from scipy.spatial import ConvexHull, Delaunay, cKDTree


@dataclasses.dataclass(frozen=True)
class SegmentConfig:
    """Tolerances of ``segment`` (metres unless stated).

    Example:
      >>> cfg = SegmentConfig(contact_tol=0.02)
      >>> cfg.contact_tol, SegmentConfig().contact_tol
      (0.02, 0.03)
    """

    sigma_1m: float = 0.002
    """Assumed depth noise at 1 m; inlier thresholds scale with σ(r) = sigma_1m · r²."""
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
      >>> from scoopjax import scene
      >>> spec = scene.wall_scene("pasta_pack")
      >>> c = scene.render(jax.random.key(0), spec, spec.camera(160, 120))
      >>> table = segment_scene(c).planes[0]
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
    """What the plane is: "table", "wall", "box_wall", "box_floor", "object_face" or "other"
    (from its normal against ``up`` and its role in the scene; see ``segment``)."""
    evidence: str = ""
    """Why it touches: "visible" (target points near the plane's own points), "support" (the
    nearest up-facing plane under the target), "hidden side" (the target's completed back),
    "extent" (the target reaches the plane in front of its visible extent), or ""."""
    hidden_contact_points: int = 0
    """Points of the target's completed hidden side within ``contact_tol`` of the plane, inside
    the plane's visible extent."""


@dataclasses.dataclass(frozen=True, eq=False)
class Scene:
    """Segmentation result. Masks follow the input's point order flattened to (N,).

    Example:
      >>> import jax
      >>> from scoopjax import scene
      >>> spec = scene.wall_scene("pasta_pack")
      >>> c = scene.render(jax.random.key(0), spec, spec.camera(160, 120))
      >>> seg = segment_scene(c)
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

    @property
    def candidates(self) -> tuple[Plane, ...]:
        """The planes the object touches, most contact evidence first.

        Example:
          >>> import jax
          >>> from scoopjax import scene
          >>> spec = scene.wall_scene("pasta_pack")
          >>> c = scene.render(jax.random.key(0), spec, spec.camera(160, 120))
          >>> sorted(p.kind for p in segment_scene(c).candidates)
          ['table', 'wall']
        """
        return tuple(sorted((p for p in self.planes if p.touches), key=lambda p: -p.contact_points))


_OFFSETS = ((0, 1), (1, 0), (1, 1), (1, -1), (0, 2), (2, 0), (2, 2), (2, -2))
"""Image-grid neighbours linked in organised clouds (2-pixel steps bridge a dropped pixel)."""


def _components(P: np.ndarray, group: np.ndarray, shape: tuple[int, int] | None, tol: float) -> np.ndarray:
    """(N,) component id of points with group ≥ 0, linking same-group neighbours within tol; −1 else."""
    N = len(P)
    rows, cols = [], []
    if shape is not None:
        H, W = shape
        gid = group.reshape(H, W)
        Pg = P.reshape(H, W, 3)
        idx = np.arange(N).reshape(H, W)
        for dv, du in _OFFSETS:
            v0, v1 = 0, H - dv
            u0, u1 = max(0, -du), W - max(0, du)
            a = (slice(v0, v1), slice(u0, u1))
            b = (slice(v0 + dv, v1 + dv), slice(u0 + du, u1 + du))
            ok = (gid[a] >= 0) & (gid[a] == gid[b])
            d2 = np.sum((Pg[a] - Pg[b]) ** 2, axis=-1)
            ok &= d2 < tol * tol
            rows.append(idx[a][ok])
            cols.append(idx[b][ok])
    else:
        sel = np.flatnonzero(group >= 0)
        pairs = cKDTree(P[sel]).query_pairs(tol, output_type="ndarray")
        if len(pairs):
            a, b = sel[pairs[:, 0]], sel[pairs[:, 1]]
            same = group[a] == group[b]
            rows.append(a[same])
            cols.append(b[same])
    r = np.concatenate(rows) if rows else np.zeros(0, dtype=int)
    c = np.concatenate(cols) if cols else np.zeros(0, dtype=int)
    g = sp.coo_matrix((np.ones(len(r), dtype=np.int8), (r, c)), shape=(N, N))
    _, lab = connected_components(g, directed=False)
    lab = np.where(group >= 0, lab, -1)
    # renumber to 0..K-1 by decreasing size
    valid = lab >= 0
    uniq, inv, counts = np.unique(lab[valid], return_inverse=True, return_counts=True)
    order = np.argsort(-counts, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    out = np.full(N, -1)
    out[valid] = rank[inv]
    return out


def _fit_plane(X: np.ndarray) -> tuple[np.ndarray, float]:
    """Least-squares plane (unit normal, offset) through (K, 3) points."""
    c = X.mean(0)
    _, _, vt = np.linalg.svd(X - c, full_matrices=False)
    n = vt[2]
    return n, float(n @ c)


def _ransac(rng: np.random.Generator, X: np.ndarray, thr: np.ndarray, cfg: SegmentConfig):
    """Best plane of (K, 3) points with per-point thresholds: (normal, offset, inlier mask)."""
    m = min(cfg.ransac_sample, len(X))
    s = rng.choice(len(X), size=m, replace=False)
    S, ts = X[s], thr[s]
    tri = rng.integers(0, m, size=(cfg.ransac_hypotheses, 3))
    a, b, c = S[tri[:, 0]], S[tri[:, 1]], S[tri[:, 2]]
    n = np.cross(b - a, c - a)
    ln = np.linalg.norm(n, axis=1)
    good = ln > 1e-9
    n = n[good] / ln[good, None]
    d = np.einsum("ij,ij->i", n, a[good])
    score = (np.abs(S @ n.T - d) < ts[:, None]).sum(0)
    k = int(np.argmax(score))
    nb, db = n[k], d[k]
    for _ in range(2):
        inl = np.abs(X @ nb - db) < thr
        if inl.sum() < 3:
            break
        fit = X[inl]
        if len(fit) > 50_000:
            fit = fit[rng.choice(len(fit), 50_000, replace=False)]
        nb, db = _fit_plane(fit)
    return nb, db, np.abs(X @ nb - db) < thr


def _rng_from(key) -> np.random.Generator:
    """A numpy Generator from an int seed, a jax key or None (seed 0)."""
    if key is None:
        return np.random.default_rng(0)
    if isinstance(key, (int, np.integer)):
        return np.random.default_rng(int(key))
    import jax
    import jax.numpy as jnp

    data = jax.random.key_data(key) if jnp.issubdtype(key.dtype, jax.dtypes.prng_key) else key
    return np.random.default_rng(np.asarray(data, dtype=np.uint32).ravel())


def _sub(rng: np.random.Generator, idx: np.ndarray, m: int) -> np.ndarray:
    """At most m of the indices ``idx`` (random, without replacement)."""
    return idx if len(idx) <= m else rng.choice(idx, m, replace=False)


def _pick_target(rng, P, X, vp, group, patch, cluster, models, axis, target, cfg) -> np.ndarray:
    """(N,) mask of the target: a group of clusters and plane patches joined by convex edges.

    Nodes are the off-plane clusters and the plane patches. A patch A and a node B are joined
    when they touch and B's points near A lie behind A's plane (for two patches, each behind the
    other): the faces of one convex-edged object. Support surfaces (the object in front of them)
    and concave corners (table–wall, box floor–walls) are never joined. The target is the
    group of at most ``max_object_extent`` nearest the optical axis (or the caller's point).
    """
    nodes = []  # (indices, plane id or -1)
    min_patch = max(cfg.min_cluster_points, int(cfg.min_patch_fraction * len(X)))
    for c in range(int(cluster.max()) + 1 if np.any(cluster >= 0) else 0):
        idx = np.flatnonzero(cluster == c)
        if len(idx) < cfg.min_cluster_points:
            break  # components are numbered by decreasing size
        nodes.append((idx, -1))
    main_patch = {}
    for pid in range(int(patch.max()) + 1 if np.any(patch >= 0) else 0):
        idx = np.flatnonzero(patch == pid)
        if len(idx) < min_patch:
            continue
        k = int(group[idx[0]])
        main_patch.setdefault(k, len(nodes))
        nodes.append((idx, k))
    subs = [P[_sub(rng, idx, 1500)] for idx, _ in nodes]
    lo = np.stack([s.min(0) for s in subs])
    hi = np.stack([s.max(0) for s in subs])
    trees = [cKDTree(s) for s in subs]
    parent = list(range(len(nodes)))

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    def behind(a, b):
        """Median signed distance, to patch a's plane, of b's points near a."""
        n, d = models[nodes[a][1]]
        dist, _ = trees[a].query(subs[b], distance_upper_bound=cfg.face_radius)
        near = subs[b][np.isfinite(dist)]
        return float(np.median(near @ n - d)) if len(near) else 0.0

    tol = cfg.cluster_tol
    for a in range(len(nodes)):
        if nodes[a][1] < 0:
            continue
        for b in range(len(nodes)):
            if b == a or (nodes[b][1] >= 0 and b < a):
                continue
            if np.any(lo[b] > hi[a] + tol) or np.any(lo[a] > hi[b] + tol):
                continue
            dist, _ = trees[a].query(subs[b], distance_upper_bound=tol)
            if not np.any(np.isfinite(dist)):
                continue
            if behind(a, b) < -cfg.behind_tol and (nodes[b][1] < 0 or behind(b, a) < -cfg.behind_tol):
                parent[find(a)] = find(b)
    roots = np.array([find(i) for i in range(len(nodes))])
    best, best_score = None, np.inf
    ax = np.asarray(axis, dtype=float) if axis is not None else X.mean(0) - vp
    ax = ax / np.linalg.norm(ax)
    for r in np.unique(roots):
        members = np.flatnonzero(roots == r)
        pts = np.concatenate([subs[i] for i in members])
        q = pts - pts.mean(0)
        _, _, vt = np.linalg.svd(q, full_matrices=False)
        ext = np.percentile(q @ vt[0], 99) - np.percentile(q @ vt[0], 1)
        if ext > cfg.max_object_extent:
            continue
        if all(nodes[i][1] >= 0 and main_patch.get(nodes[i][1]) == i for i in members) and len(members) == 1:
            if len(nodes[members[0]][0]) > 0.25 * len(X):
                continue
        c = pts.mean(0)
        if target is not None:
            score = np.linalg.norm(c - np.asarray(target, dtype=float))
        else:
            w = c - vp
            along = w @ ax
            score = np.linalg.norm(w - along * ax) if along > 0 else np.inf
        if score < best_score:
            best, best_score = members, score
    if best is None:
        raise ValueError("no object cluster: nothing small enough off the planes")
    obj = np.zeros(len(P), dtype=bool)
    for i in best:
        obj[nodes[i][0]] = True
    # pieces of one object that the clustering split (a bowl's rim): off-plane clusters within
    # merge_tol of the target, as long as the target stays small enough
    chosen = set(int(i) for i in best)
    grown = True
    while grown:
        grown = False
        tree = cKDTree(np.concatenate([subs[i] for i in chosen]))
        for i, (idx, k) in enumerate(nodes):
            if k >= 0 or i in chosen:
                continue
            dist, _ = tree.query(subs[i], distance_upper_bound=cfg.merge_tol)
            if not np.any(np.isfinite(dist)):
                continue
            # a cluster resting on (in front of) one of the target's faces is another object
            if any(nodes[a][1] >= 0 and main_patch.get(nodes[a][1]) == a and behind(a, i) > cfg.behind_tol
                   for a in chosen):
                continue
            pts = np.concatenate([subs[j] for j in chosen | {i}])
            q = pts - pts.mean(0)
            _, _, vt = np.linalg.svd(q, full_matrices=False)
            if np.percentile(q @ vt[0], 99) - np.percentile(q @ vt[0], 1) <= cfg.max_object_extent:
                chosen.add(i)
                obj[idx] = True
                grown = True
                break
    # a secondary patch of a plane enclosed by the target (a bowl's inner floor) is the target's
    O = P[obj]
    for i, (idx, k) in enumerate(nodes):
        if k < 0 or obj[idx[0]] or main_patch.get(k) == i:
            continue
        n, d = models[k]
        e1 = np.cross(n, [1.0, 0, 0] if abs(n[0]) < 0.9 else [0, 1.0, 0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(n, e1)
        fo = np.c_[O @ e1, O @ e2]
        if len(fo) < 4:
            continue
        try:
            tri = Delaunay(fo[_sub(rng, np.arange(len(fo)), 3000)])
        except Exception:  # degenerate footprint
            continue
        c = P[idx].mean(0)
        if tri.find_simplex(np.array([[c @ e1, c @ e2]]))[0] >= 0:
            obj[idx] = True
    return obj


def _frame(n: np.ndarray) -> np.ndarray:
    """(2, 3) orthonormal in-plane axes of a plane with unit normal n."""
    e1 = np.cross(n, [1.0, 0, 0] if abs(n[0]) < 0.9 else [0, 1.0, 0])
    e1 /= np.linalg.norm(e1)
    return np.stack([e1, np.cross(n, e1)])


def _frame_along(n: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """(2, 3) in-plane axes of a plane with unit normal n that follow (K, 3) points Q: the first is
    their principal direction in the plane (sign fixed by the third moment), so that rasters and
    angle bins built on it move with the scene (rigid-motion invariant)."""
    F = _frame(n)
    q = (Q - Q.mean(0)) @ F.T
    if len(q) < 2:
        return F
    _, vec = np.linalg.eigh(q.T @ q)
    e1 = vec[:, 1] @ F
    if np.sum(((Q - Q.mean(0)) @ e1) ** 3) < 0:
        e1 = -e1
    return np.stack([e1, np.cross(n, e1)])


def _reassign(X: np.ndarray, label: np.ndarray, models, thr: np.ndarray) -> np.ndarray:
    """(K,) plane of each point of X (−1 stays −1): the plane with the smallest residual among those
    whose inlier band (``thr``) holds it, so that edges shared by two planes are split between them."""
    on = np.flatnonzero(label >= 0)
    if len(models) < 2 or not len(on):
        return label
    N = np.stack([m[0] for m in models])
    D = np.array([m[1] for m in models])
    res = np.abs(X[on] @ N.T - D)
    res = np.where(res < thr[on, None], res, np.inf)
    res[np.arange(len(on)), label[on]] = np.minimum(res[np.arange(len(on)), label[on]], thr[on])
    out = label.copy()
    out[on] = np.argmin(res, axis=1)
    return out


def _foot(P, obj, group, models, vp, cfg) -> np.ndarray:
    """Indices of plane points within ``band`` of the target that lie nearer the target's local
    surface (a plane through its ``foot_neighbours`` nearest points) than their own plane."""
    on = np.flatnonzero(group >= 0)
    O = P[obj]
    if not len(on) or len(O) < cfg.foot_neighbours:
        return np.zeros(0, dtype=int)
    tree = cKDTree(O)
    dist, _ = tree.query(P[on], distance_upper_bound=cfg.band)
    near = on[np.isfinite(dist)]
    if not len(near):
        return near
    _, nb = tree.query(P[near], k=cfg.foot_neighbours)
    Q = O[nb]  # (M, k, 3)
    c = Q.mean(1)
    C = np.einsum("mki,mkj->mij", Q - c[:, None], Q - c[:, None])
    lam, vec = np.linalg.eigh(C)
    nl = vec[:, :, 0]  # local surface normal (smallest eigenvalue)
    flat = lam[:, 0] < cfg.foot_flatness * np.maximum(lam.sum(1), 1e-12)
    r_obj = np.abs(np.einsum("mi,mi->m", P[near] - c, nl))
    nd = np.stack([models[g][0] for g in group[near]])
    od = np.array([models[g][1] for g in group[near]])
    r_pl = np.abs(np.einsum("mi,mi->m", P[near], nd) - od)
    sig = cfg.sigma_1m * np.sum((P[near] - vp) ** 2, axis=1)
    return near[(r_pl > cfg.band_k_sigma * sig) | (flat & (r_obj < r_pl) & (r_pl > cfg.foot_k_sigma * sig))]


def _layers(P, obj, group, models, cfg) -> np.ndarray:
    """(N,) mask of plane points that are a layer of the target: inside the target's filled footprint
    on their plane (eroded by two cells), in groups lying ``layer_tol`` in front of the plane on average."""
    out = np.zeros(len(P), dtype=bool)
    O = P[obj]
    if len(O) < 3:
        return out
    cell = cfg.footprint_cell
    inside = np.full(len(P), -1)
    for k, (n, d) in enumerate(models):
        idx = np.flatnonzero(group == k)
        if not len(idx):
            continue
        F = _frame_along(n, O)
        q = O @ F.T
        lo = q.min(0) - 3 * cell
        ij = np.floor((q - lo) / cell).astype(int)
        occ = np.zeros(tuple(ij.max(0) + 4), dtype=bool)
        occ[ij[:, 0], ij[:, 1]] = True
        occ = ndimage.binary_closing(occ, iterations=1)
        occ = ndimage.binary_erosion(ndimage.binary_fill_holes(occ), iterations=2)
        pij = np.floor((P[idx] @ F.T - lo) / cell).astype(int)
        ok = np.all((pij >= 0) & (pij < occ.shape), axis=1)
        sel = idx[ok][occ[pij[ok, 0], pij[ok, 1]]]
        inside[sel] = k
    sel = np.flatnonzero(inside >= 0)
    if not len(sel):
        return out
    comp = _components(P[sel], inside[sel], None, cfg.cluster_tol)  # few points: a k-d tree
    res = np.zeros(len(sel))
    for k, (n, d) in enumerate(models):
        s = inside[sel] == k
        res[s] = P[sel[s]] @ n - d
    total = np.bincount(comp, weights=res)
    count = np.bincount(comp)
    mean = total / np.maximum(count, 1)
    out[sel] = (mean[comp] > cfg.layer_tol) & (count[comp] >= 3)
    return out


def _fit_circle(q: np.ndarray) -> tuple[np.ndarray, float]:
    """Algebraic least-squares circle (centre (2,), radius) through (K, 2) points."""
    A = np.c_[2 * q, np.ones(len(q))]
    sol, *_ = np.linalg.lstsq(A, np.sum(q * q, axis=1), rcond=None)
    c = sol[:2]
    return c, float(np.sqrt(max(sol[2] + c @ c, 0.0)))


def _hidden_side(O: np.ndarray, up: np.ndarray, cfg) -> np.ndarray:
    """(V, 3) points completing the target's unseen side: in each slice across ``up`` whose points
    fit a circle well over a wide enough arc, the circle's uncovered 10° bins (round objects are round
    behind too). Slices that fit no circle (flat faces, irregular shapes) add nothing."""
    if len(O) < cfg.circle_min_points:
        return np.zeros((0, 3))
    F = _frame_along(up, O)
    h = O @ up
    q = O @ F.T
    b = np.floor((h - h.min()) / cfg.slice_height).astype(int)
    order = np.argsort(b, kind="stable")
    cuts = np.flatnonzero(np.diff(b[order])) + 1
    out = []
    bins = np.arange(36)
    ang = (bins + 0.5) * np.pi / 18
    for sl in np.split(order, cuts):
        if len(sl) < cfg.circle_min_points:
            continue
        qs = q[sl]
        c, R = _fit_circle(qs)
        for _ in range(2):
            r = np.abs(np.linalg.norm(qs - c, axis=1) - R)
            inl = r < cfg.circle_tol
            if inl.sum() < cfg.circle_min_points:
                break
            c, R = _fit_circle(qs[inl])
        r = np.abs(np.linalg.norm(qs - c, axis=1) - R)
        inl = r < cfg.circle_tol
        if (inl.sum() < max(cfg.circle_min_points, cfg.circle_min_inliers * len(sl))
                or not 0.005 < R < cfg.max_object_extent / 2
                or np.sqrt(np.mean(r[inl] ** 2)) > cfg.circle_rms):
            continue
        a = np.arctan2(qs[inl, 1] - c[1], qs[inl, 0] - c[0])
        seen = np.zeros(36, dtype=bool)
        seen[(np.floor((a % (2 * np.pi)) / (np.pi / 18)).astype(int)) % 36] = True
        if 10.0 * seen.sum() < cfg.circle_min_arc_deg:
            continue
        hid = ang[~seen]
        pts2 = c + R * np.c_[np.cos(hid), np.sin(hid)]
        hz = float(np.median(h[sl]))
        out.append(pts2 @ F + hz * up)
    return np.concatenate(out) if out else np.zeros((0, 3))


def _hull_contains(pts2: np.ndarray, query2: np.ndarray) -> np.ndarray:
    """(Q,) whether each (Q, 2) point lies in the convex hull of (K, 2) points."""
    if len(pts2) < 4 or not len(query2):
        return np.zeros(len(query2), dtype=bool)
    try:
        eq = ConvexHull(pts2).equations  # (F, 3): a · x + b ≤ 0 inside
    except Exception:  # degenerate (collinear) extent
        return np.zeros(len(query2), dtype=bool)
    return np.all(query2 @ eq[:, :2].T + eq[:, 2] <= 1e-9, axis=1)


def _evidence(rng, P, O, group, models, up, cfg):
    """The detected planes with their contact evidence and kinds, and the ``up`` direction used.

    Returns ([(model index, Plane), ...] in detection order, (3,) unit up).
    """
    kept = [k for k in range(len(models)) if np.sum(group == k) >= cfg.min_cluster_points]
    Osub = O[_sub(rng, np.arange(len(O)), 2000)]
    rows = []
    for k in kept:
        n, d = models[k]
        pts = P[group == k]
        pts = pts if len(pts) <= 20_000 else pts[rng.choice(len(pts), 20_000, replace=False)]
        s = O @ n - d
        near = np.flatnonzero(np.abs(s) < cfg.contact_tol)
        cp = 0
        if len(near):
            dist, _ = cKDTree(pts).query(O[near], distance_upper_bound=cfg.support_radius)
            cp = int(np.isfinite(dist).sum())
        gap = float(np.percentile(s, 2)) if len(s) else float("inf")
        F = _frame(n)
        sub = pts[_sub(rng, np.arange(len(pts)), 3000)]
        ext2 = sub @ F.T
        reach = len(near) >= cfg.min_contact_points and gap < cfg.contact_tol and \
            np.mean(_hull_contains(ext2, Osub @ F.T)) >= cfg.min_overlap
        rows.append(dict(k=k, n=n, d=float(d), count=int(np.sum(group == k)), cp=cp, gap=gap, F=F,
                         ext2=ext2, sub=sub, reach=reach,
                         visible=cp >= cfg.min_contact_points and gap < cfg.contact_tol,
                         cuts=gap < -cfg.max_penetration))
    if up is None:  # the largest plane the target visibly touches (its support), else the largest
        touch = [r for r in rows if r["visible"] and not r["cuts"]] or rows
        up = max(touch, key=lambda r: r["count"])["n"] if touch else np.array([0.0, 0.0, 1.0])
    up = np.asarray(up, dtype=float)
    up = up / np.linalg.norm(up)
    cos_a, sin_a = np.cos(np.radians(cfg.up_angle_deg)), np.sin(np.radians(cfg.up_angle_deg))
    for r in rows:
        a = float(r["n"] @ up)
        r["orient"] = "up" if a > cos_a else "vertical" if abs(a) < sin_a else "other"

    # support: the nearest up-facing plane under the target's centre that it does not cut
    centre = O.mean(0) if len(O) else np.zeros(3)
    below = [r for r in rows if r["orient"] == "up" and not r["cuts"]
             and _hull_contains(r["ext2"], (centre @ r["F"].T)[None])[0]]
    support = min(below, key=lambda r: r["gap"]) if below else None

    # the hidden side: completed slices, evidence for vertical planes inside their visible extent
    V = _hidden_side(O, up, cfg)
    for r in rows:
        r["hcp"] = 0
        if r["orient"] == "vertical" and len(V):
            s = V @ r["n"] - r["d"]
            near = np.abs(s) < cfg.contact_tol
            if near.any():
                r["hcp"] = int(_hull_contains(r["ext2"], V[near] @ r["F"].T).sum())

    _kinds(rows, up, support, cfg)
    out = []
    for r in rows:
        shadowed = support is not None and r is not support and r["orient"] == "up" \
            and r["d"] / (r["n"] @ up) < support["d"] / (support["n"] @ up) - cfg.layer_tol  # under it
        evidence = ""
        if not r["cuts"] and not shadowed:
            if r["visible"]:
                evidence = "visible"
            elif r is support and r["gap"] < cfg.support_gap:
                evidence = "support"
            elif r["hcp"] >= cfg.min_contact_points:
                evidence = "hidden side"
            elif r["reach"]:
                evidence = "extent"
        out.append((r["k"], Plane(r["n"], r["d"], r["count"], r["cp"], r["gap"], bool(evidence),
                                  r["kind"], evidence, r["hcp"])))
    return out, up


def _kinds(rows, up, support, cfg) -> None:
    """Set each row's "kind" from its orientation against ``up`` and its role among the planes.

    The lowest up-facing plane is the table. When the target's support is another up-facing plane
    (it rests inside a container), that plane is the box floor and the vertical planes that face
    another one, stand on the floor, end at a rim (another up-facing plane) or back onto a box wall
    are box walls. Other vertical planes are walls when their visible extent reaches
    ``wall_min_extent`` and object faces when not; everything else is "other".
    """
    height = {i: r["d"] / (r["n"] @ up) for i, r in enumerate(rows) if r["orient"] == "up"}
    table = min(height, key=height.get) if height else None
    inside = support is not None and rows.index(support) != table
    box = set()
    if inside:
        h_floor = height[rows.index(support)]
        rims = [h for i, h in height.items() if h > h_floor + cfg.contact_tol]
        vert = [i for i, r in enumerate(rows) if r["orient"] == "vertical"]

        def side(a, b):
            """Median signed distance of plane a's points to plane b."""
            return float(np.median(rows[a]["sub"] @ rows[b]["n"] - rows[b]["d"]))

        for i in vert:
            h = rows[i]["sub"] @ up
            lo, hi = np.percentile(h, 1), np.percentile(h, 99)
            faces = any(rows[i]["n"] @ rows[j]["n"] < -0.9 and side(i, j) > 0 and side(j, i) > 0 for j in vert)
            if faces or abs(lo - h_floor) < cfg.contact_tol or any(abs(hi - h) < cfg.contact_tol for h in rims):
                box.add(i)
        for i in vert:  # the outer face of a box wall, back to back with its inner face
            if i not in box and any(rows[i]["n"] @ rows[j]["n"] < -0.9 and -0.03 < side(i, j) < 0 for j in box):
                box.add(i)
    for i, r in enumerate(rows):
        if i == table:
            r["kind"] = "table"
        elif inside and r is support:
            r["kind"] = "box_floor"
        elif i in box:
            r["kind"] = "box_wall"
        elif r["orient"] == "vertical":
            e = np.percentile(r["ext2"], 99, axis=0) - np.percentile(r["ext2"], 1, axis=0)
            r["kind"] = "wall" if e.max() >= cfg.wall_min_extent else "object_face"
        else:
            r["kind"] = "other"


def segment(points: np.ndarray, viewpoint, *, axis=None, target=None, up=None, key=None,
            config: SegmentConfig = SegmentConfig()) -> Scene:
    """Find the planes, the target object's cluster and the planes it touches.

    Args:
      points: (H, W, 3) organised cloud (NaN = no return) or (N, 3) points, metres, any fixed
        frame (the scene's world frame for ``scoopjax.scene`` clouds).
      viewpoint: (3,) camera centre in the same frame, metres.
      axis: optional (3,) optical-axis direction; the target is the cluster whose centroid is
        nearest the axis through the viewpoint (default: the direction to the centroid of all
        valid points).
      target: optional (3,) point: pick the cluster nearest to it instead.
      up: optional (3,) anti-gravity direction (default: the normal of the largest plane the
        target visibly touches). It decides which planes are supports (the nearest up-facing plane
        under the target is touched even where the resting contact is hidden), the slices in which
        the target's hidden side is completed, and the planes' kinds.
      key: seed of the RANSAC sampling (int, jax key or None = 0).
      config: tolerances.

    Returns:
      A ``Scene``. ``Scene.candidates`` are the candidate sliding planes, normals out of the
      surface toward the object.

    Raises:
      ValueError: for an empty cloud, no finite point, no plane, or no object cluster.

    Example:
      >>> import jax
      >>> from scoopjax import scene
      >>> spec = scene.table_scene("chips_can")
      >>> c = scene.render(jax.random.key(0), spec, spec.camera(160, 120))
      >>> seg = segment(c.points, c.viewpoint, axis=c.camera.T_world_camera[:3, 2], up=(0, 0, 1))
      >>> len(seg.candidates), seg.object_cloud.shape[1]
      (1, 3)
    """
    P = np.asarray(points, dtype=float)
    if P.ndim == 3 and P.shape[-1] == 3:
        shape = P.shape[:2]
    elif P.ndim == 2 and P.shape[-1] == 3:
        shape = None
    else:
        raise ValueError(f"points must be (H, W, 3) or (N, 3), got shape {P.shape}")
    P = P.reshape(-1, 3)
    if len(P) == 0:
        raise ValueError("empty cloud: no points to segment")
    valid = np.all(np.isfinite(P), axis=1)
    nv = int(valid.sum())
    if nv == 0:
        raise ValueError("no valid point: the cloud (depth image) is all NaN or infinite")
    vp = np.asarray(viewpoint, dtype=float).reshape(3)
    if not np.all(np.isfinite(vp)):
        raise ValueError(f"viewpoint must be finite, got {vp.tolist()}")
    if up is not None:
        up = np.asarray(up, dtype=float).reshape(3)
        if not np.all(np.isfinite(up)) or np.linalg.norm(up) < 1e-9:
            raise ValueError(f"up must be a finite non-zero (3,) direction, got {up.tolist()}")
    rng = _rng_from(key)
    cfg = config
    N = len(P)
    idx_valid = np.flatnonzero(valid)
    X = P[valid]
    r = np.linalg.norm(X - vp, axis=1)
    sig = cfg.sigma_1m * r * r
    thr = cfg.k_sigma * sig + cfg.min_thr

    # 1. planes by sequential RANSAC
    group = np.full(N, -1)
    models: list[tuple[np.ndarray, float]] = []
    rem = np.ones(nv, dtype=bool)
    min_pts = max(cfg.min_plane_points, int(cfg.min_plane_fraction * nv))
    for _ in range(2 * cfg.max_planes):
        if len(models) == cfg.max_planes:
            break
        k = len(models)
        ri = np.flatnonzero(rem)
        if len(ri) < min_pts:
            break
        n, d, inl = _ransac(rng, X[ri], thr[ri], cfg)
        if inl.sum() < min_pts:
            break
        res = (X[ri[inl]] @ n - d) / sig[ri[inl]]
        if np.sqrt(np.mean(res * res)) > cfg.max_rms_sigma:
            rem[ri[inl]] = False  # a curved surface inside the band, not a plane: skip it
            continue
        if n @ vp - d < 0:
            n, d = -n, -d
        models.append((n, d))
        group[idx_valid[ri[inl]]] = k
        rem[ri[inl]] = False
    if not models:
        raise ValueError(f"no plane found: no plane holds {min_pts} of the {nv} valid points")

    # points in two planes' bands (edges, corners, rims) go to the nearer plane
    group[idx_valid] = _reassign(X, group[idx_valid], models, thr)

    # split plane inliers into patches; drop small ones back to the pool
    patch = _components(P, group, shape, cfg.cluster_tol)
    counts = np.bincount(patch[patch >= 0]) if np.any(patch >= 0) else np.zeros(0, int)
    small = (patch >= 0) & (counts[np.maximum(patch, 0)] < cfg.min_cluster_points)
    group[small] = -1
    patch[small] = -1

    # refit each plane on its own patches, down-weighting points off the core of the band
    for k, (n, d) in enumerate(models):
        idx = np.flatnonzero(group == k)
        if len(idx) < 3:
            continue
        Y = P[idx]
        sy = cfg.sigma_1m * np.sum((Y - vp) ** 2, axis=1)
        for _ in range(2):
            core = np.abs(Y @ n - d) < 2.0 * sy + 0.5 * cfg.min_thr
            if core.sum() < 3:
                break
            n2, d2 = _fit_plane(Y[core])
            n, d = (n2, d2) if n2 @ n > 0 else (-n2, -d2)
        models[k] = (n, d)

    # 2. clusters of the off-plane points
    off = np.where(valid & (group < 0), 0, -1)
    cluster = _components(P, off, shape, cfg.cluster_tol)
    obj = _pick_target(rng, P, X, vp, group, patch, cluster, models, axis, target, cfg)
    group[obj] = -1
    patch[obj] = -1

    # 3. the target's foot (plane points nearer its local surface) and layers (inside its footprint)
    if cfg.band > 0:
        give = _foot(P, obj, group, models, vp, cfg)
        obj[give] = True
        group[give] = -1
    lay = _layers(P, obj, group, models, cfg)
    obj |= lay
    group[lay] = -1

    # 4. planes with contact evidence
    O = P[obj]
    planes, up = _evidence(rng, P, O, group, models, up, cfg)
    plane_index = np.full(N, -1)
    for i, (k, _) in enumerate(planes):
        plane_index[group == k] = i
    cluster = np.where(obj, -1, cluster)
    return Scene(tuple(p for _, p in planes), plane_index, obj, cluster, O, vp, up)


def segment_scene(cloud, *, target=None, key=None, config: SegmentConfig = SegmentConfig()) -> Scene:
    """``segment`` of a ``scoopjax.scene.SceneCloud`` (organised points, its camera's axis).

    Args:
      cloud: a ``SceneCloud`` from ``scoopjax.scene.render``.
      target: optional (3,) world point near the object to pick.
      key: RANSAC seed.
      config: tolerances.

    Returns:
      A ``Scene`` whose masks are over ``cloud.points.reshape(-1, 3)``; ``up`` is the scene's +z.

    Example:
      >>> import jax
      >>> from scoopjax import scene
      >>> spec = scene.wall_scene("pasta_pack")
      >>> c = scene.render(jax.random.key(0), spec, spec.camera(160, 120))
      >>> seg = segment_scene(c, key=0)
      >>> len(seg.planes), seg.up.tolist()
      (2, [0.0, 0.0, 1.0])
    """
    axis = np.asarray(cloud.camera.T_world_camera)[:3, 2]
    return segment(cloud.points, cloud.viewpoint, axis=axis, target=target, up=(0.0, 0.0, 1.0), key=key,
                   config=config)


def candidate_planes(cloud, **kwargs) -> tuple[Plane, ...]:
    """The candidate sliding planes of a scene cloud: ``segment_scene(cloud).candidates``.

    Args:
      cloud: a ``SceneCloud`` from ``scoopjax.scene.render``.
      **kwargs: passed to ``segment_scene`` (target, key, config).

    Returns:
      The touched planes (normals toward the object, input frame), most contact evidence first.

    Example:
      >>> import jax
      >>> from scoopjax import scene
      >>> spec = scene.wall_scene("pasta_pack")
      >>> c = scene.render(jax.random.key(0), spec, spec.camera(160, 120))
      >>> [p.kind for p in candidate_planes(c)]
      ['table', 'wall']
    """
    return segment_scene(cloud, **kwargs).candidates


def object_metrics(seg: Scene, labels: np.ndarray, outlier: np.ndarray | None = None,
                   target_label: int = 4) -> tuple[float, float]:
    """(recall, precision) of ``seg.object_mask`` against ground-truth labels.

    True positives are predicted points labelled ``target_label`` that are not outliers; recall
    is over the non-outlier target points, precision over every predicted point.

    Args:
      seg: a segmentation result.
      labels: ground-truth labels of the same points (any shape with N elements).
      outlier: optional bool mask of gross depth errors (same size).
      target_label: the label of the object (``scoopjax.scene.Label.TARGET``).

    Returns:
      (recall, precision), each in [0, 1].

    Example:
      >>> import jax
      >>> from scoopjax import scene
      >>> spec = scene.wall_scene("pasta_pack")
      >>> c = scene.render(jax.random.key(0), spec, spec.camera(160, 120))
      >>> recall, precision = object_metrics(segment_scene(c), c.labels, c.outlier)
      >>> recall > 0.95 and precision > 0.95
      True
    """
    lab = np.asarray(labels).reshape(-1)
    ok = np.ones_like(lab, dtype=bool) if outlier is None else ~np.asarray(outlier).reshape(-1)
    truth = (lab == target_label) & ok
    pred = seg.object_mask
    tp = np.sum(pred & truth)
    return float(tp / max(truth.sum(), 1)), float(tp / max(pred.sum(), 1))
