"""Static model configuration: shapes, counts and loop lengths (hashable; a jit static argument)."""

from __future__ import annotations

import dataclasses
import math


@dataclasses.dataclass(frozen=True)
class ModelConfig:
    """How the quasi-static grasp model is discretised. Equal instances never recompile.

    Every field changes either an array shape or a loop length, or is a constant folded into the
    compiled program; numbers that should be traced (bounds, weights) live elsewhere.

    Raises:
      ValueError: ``n_points`` below 32, ``closing_step`` outside (0, 0.5] rad, a non-positive
        ``length_unit``, ``area_subsamples`` below 1, ``finger_points`` outside [1, n_points] or
        ``slab_tiers`` not increasing positive ints, ``area_tiers`` not increasing fractions in
        (0, 1).

    Example:
      >>> cfg = ModelConfig(n_points=256)
      >>> cfg.n_points, cfg.closing_step, cfg == ModelConfig(n_points=256)  # equal: same compile
      (256, 0.05, True)
      >>> ModelConfig(n_points=8)
      Traceback (most recent call last):
      ...
      ValueError: n_points must be at least 32, got 8
    """

    n_points: int = 1024
    """Object points after resampling (N); clouds are padded/resampled to this with a mask."""
    closing_step: float = 0.05
    """Flexion increment per closing sweep (rad); SynGrasp's planner uses 0.1."""
    contact_margin: float = 0.003
    """Palm contacts (and support contacts without ``support_footprint``) use object points within
    this distance (m)."""
    support_footprint: bool = True
    """Support contact from the object's footprint on the scoop: the hidden side is the visible
    silhouette extruded onto the sliding plane (the physics check's cloud model; the paper closes
    the cluster into a surface with the Crust algorithm before planning). A camera never sees the
    face an object rests on: against a wall the nearest view-cloud points of the Table III objects
    lie 3–9 mm off it, so the visible-points rule (False) finds no support contact there."""
    hidden_contact_tol: float = 0.03
    """The gap a hidden resting contact leaves in a view cloud (m): the object rests on the sliding
    plane, and its footprint supports it, when its lowest valid point lies within this of the
    plane. Perception's contact tolerance (``ContactConfig.contact_tol``) defaults to it."""
    length_unit: float = 1e-3
    """Length unit of the grasp matrix (m): 1e-3 reproduces SynGrasp's mm; see quality.gii."""
    normalize_length: bool = False
    """If True, measure grasp-matrix lengths in units of the object's radius instead."""
    area_grid: int = 160
    """Footprint raster cells per side for the scoop-area term."""
    area_cell_min: float = 0.001
    """Smallest raster cell (m); cells grow with the object so the grid always covers it."""
    area_kernel_radius: int = 8
    """Largest closing-disc radius in cells (the raster's cells grow so that R ≤ this)."""
    area_subsamples: int = 4
    """Sub-cell centres per cell side (S) classified by the footprint closing; each cell stores
    the covered fraction of its S × S, so outlines resolve to cell / S."""
    finger_points: int | None = None
    """Points kept per finger after the flexion-plane slab filter (None: all N, exact). Only points
    within a finger radius of a finger's flexion plane can touch it; with a limit M, the first M of
    them are kept and any beyond M are ignored (faster, exact while no slab holds more than M)."""
    slab_tiers: tuple[int, ...] = (320,)
    """Exact speed-up of population evaluation (``objective.evaluate_batch``): each batch is closed
    over the smallest of these per-finger point counts that holds every row's slab, else over all
    N; results are identical to closing over all N. ``()`` turns it off (use that under ``vmap``).
    Ignored when ``finger_points`` is set. Each tier is one more compiled closure (≈ 3 s of the
    first ``plan`` call: 15 s with ``(320,)``, 21.5 s with ``(192, 320, 512)``). For random
    populations over the 11 Table II objects the largest slab per batch has a median of 88–294
    of 1024 points, and exceeds 320 for elongated ones (banana, spring clamp, screwdriver), whose
    batches then close over all N; ``(192, 320, 512)`` was 7 % faster summed over those objects."""
    area_tiers: tuple[float, ...] = (0.25, 0.5)
    """Exact speed-up of the area term in ``objective.evaluate_batch``: it is summed over the
    covered raster cells only, padded to the smallest of these fractions of the raster that holds
    them (else the whole raster). ``()`` turns it off."""

    def __post_init__(self) -> None:
        if self.n_points < 32:
            raise ValueError(f"n_points must be at least 32, got {self.n_points}")
        if not (0.0 < self.closing_step <= 0.5):
            raise ValueError(f"closing_step must be in (0, 0.5] rad, got {self.closing_step}")
        if self.length_unit <= 0:
            raise ValueError(f"length_unit must be positive (metres), got {self.length_unit}")
        if self.area_subsamples < 1:
            raise ValueError(f"area_subsamples must be at least 1, got {self.area_subsamples}")
        if self.finger_points is not None and not (1 <= self.finger_points <= self.n_points):
            raise ValueError("finger_points must be in [1, n_points] or None")
        tiers, fracs = tuple(self.slab_tiers), tuple(float(f) for f in self.area_tiers)
        if any(int(t) != t or t < 1 for t in tiers) or list(tiers) != sorted(set(tiers)):
            raise ValueError(f"slab_tiers must be increasing positive ints, got {self.slab_tiers!r}")
        if any(not 0.0 < f < 1.0 for f in fracs) or list(fracs) != sorted(set(fracs)):
            raise ValueError(f"area_tiers must be increasing fractions in (0, 1), got {self.area_tiers!r}")
        # Stored as tuples of Python numbers, so a list given by the caller stays hashable.
        object.__setattr__(self, "slab_tiers", tuple(int(t) for t in tiers))
        object.__setattr__(self, "area_tiers", fracs)

    def n_sweeps(self, flex_max: float) -> int:
        """Closing sweeps after which every joint is frozen or at its limit ``flex_max`` (rad).

        Args:
          flex_max: upper flexion limit (rad), ``HandParams.flex_max``.

        Returns:
          ceil(flex_max / closing_step), a static loop length.

        Example:
          >>> import math
          >>> ModelConfig().n_sweeps(math.radians(60.0))  # 1.047 rad in steps of 0.05 rad
          21
        """
        return int(math.ceil(flex_max / self.closing_step - 1e-6))
