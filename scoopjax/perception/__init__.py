"""Perception on the host (NumPy): from a depth camera's image to the object cluster and the
candidate sliding planes. ``sensors`` reads what a robot has (depth images, pinhole intrinsics,
RGB, camera poses) into organised clouds, ``rosbag`` the same from ROS bags; ``segment`` holds the
entry points (``segment``, ``segment_scene``, ``candidate_planes``, ``object_metrics``);
``config`` the settings (``SegmentConfig`` and one sub-config per stage); ``types`` the result
types (``Plane``, ``ObjectCluster``, ``Segmentation``); ``noise`` the depth-noise presets and the
estimate from the data; ``planes``, ``cluster`` and ``plane_evidence`` the stages;
``plausibility`` the rule that a target is an object the hand could grasp on its plane.
The in-plane axes the stages build rasters on come from the plane frame's home,
``scoopjax.model.geometry``; the plausibility thresholds from ``scoopjax.model.hand.HandParams``.
"""
