"""The grasp model, pure JAX: frames (``geometry``), the hand (``hand``), static settings
(``config``), clouds (``cloud``), closing and contacts (``contact``), grasp quality (``quality``),
the objectives (``objective``), their smooth surrogate (``surrogate``), the prepared planning
problem (``problem``) and the result types, bounds and decision variables (``results``).

Imports point one way: ``geometry ← hand ← contact ← quality ← objective ← problem``; nothing
here imports ``scoopjax.planning``, ``scoopjax.perception`` or the host tools.
"""
