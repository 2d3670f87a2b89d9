"""Data shipped with scoopjax: the SSG MJCF and the object meshes (found via importlib.resources)."""
