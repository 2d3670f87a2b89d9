"""Data: the paper's object set (``objects``, built from the mesh primitives of ``shapes``) and the
synthetic scene generator (``synthetic``: object clouds, table/wall/object/box scenes and their
Kinect-like depth renderings through the pinhole ``camera``); ``convex`` holds the geometry of
bodies that are unions of convex parts (half-spaces, volume, ray casting, surface samples).
"""
