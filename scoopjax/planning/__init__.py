"""Planning on a prepared ``scoopjax.Problem``: the search (``search``, the paper's GA in
``paper_ga``), the pieces every planner composes (``core``), the public jit boundaries
(``planner``: ``plan``, ``plan_batch``, ``evaluate``), the opt-in refinement (``refine``) and
robust fitness (``robust``), and the split of batches over devices (``parallel``).

Built on ``scoopjax.model``; ``planner`` imports ``refine`` and ``robust``, never the reverse.
"""
