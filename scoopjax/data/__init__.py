"""Data: the paper's object set (``objects``) and the synthetic scene generator (``synthetic``:
object clouds, table/wall/object/box scenes and their Kinect-like depth renderings).
"""
