"""Perception on the host (NumPy): scene segmentation into planes, the object cluster and the
candidate sliding planes. ``segment`` holds the entry points (``segment``, ``segment_scene``,
``candidate_planes``, ``object_metrics``); ``types`` the data types (``SegmentConfig``, ``Plane``,
``Segmentation``); ``planes``, ``cluster`` and ``plane_evidence`` the stages. The in-plane axes
the stages build rasters on come from the plane frame's home, ``scoopjax.model.geometry``.
"""
