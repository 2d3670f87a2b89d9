"""Host-side workflows built on the model, planner, perception and simulator.

Each module is one workflow; none imports the CLI (``scoopjax.cli``), and the core packages
(``model``, ``planning``, ``perception``, ``sim``) import none of them:

* ``verify``: sim-verified planning (``scoopjax.plan(..., verify=...)``).
* ``pipeline``: RGB-D capture or scene → segmentation → plausibility → a plan per candidate plane.
* ``trajectory``: a plan as timed robot waypoints (JSON schema ``scoopjax.trajectory``).
* ``design``: hand co-design (a hand's dimensions scored by planning and physics).
* ``dataset``: labelled grasp datasets (scenes × planner × physics), Parquet shards.

Importing ``scoopjax.workflows`` imports none of them.
"""
