"""Host-side workflows built on the model, planner, perception and simulator.

Each module is one workflow; none imports the CLI (``scoopjax.cli``), and the core packages
(``model``, ``planning``, ``perception``, ``sim``) import none of them:

* ``verify``: sim-verified planning (``scoopjax.plan(..., verify=...)``).
* ``pipeline``: RGB-D capture or scene → segmentation → plausibility → a plan per candidate plane.
* ``trajectory``: a plan as timed robot waypoints (JSON schema ``scoopjax.trajectory``).
* ``design``: hand co-design (a hand's dimensions scored by planning and physics).
* ``dataset``: labelled grasp datasets (scenes × planner × physics), Parquet shards.
* ``scenario``: the one trial type (an object in a scene, the planner's inputs and the physics scene).
* ``trials``: planning and physics of a set of trials; ``outcomes``: their counts by success rule;
  ``records``: the JSONL trial log, summaries and machine info of a run.

Importing ``scoopjax.workflows`` imports none of them.
"""
