"""The grasp model, pure JAX: frames (``geometry``), the hand (``hand``), static settings
(``config``), clouds (``cloud``), the signed-distance kernels (``distances``), closing and
contacts, the exact decision layer (``contact``), grasp quality (``quality``), the objectives
(``objective``), their smooth surrogate, the smooth decision layer over the same kernels
(``surrogate``), the prepared planning problem (``problem``) and the result types, bounds and
decision variables (``results``).

Imports point one way: ``geometry ← hand ← distances ← contact ← quality ← objective ← problem``
(``surrogate`` above ``objective``); nothing here imports ``scoopjax.planning``,
``scoopjax.perception`` or the host tools. ``geometry`` is also the plane frame's host home
(``plane_frame_np``, ``plane_axes_np``) for the simulator's scenes and the segmentation.
"""
