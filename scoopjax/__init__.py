"""scoopjax: grasp planning for the Soft ScoopGripper in JAX, with MuJoCo/MJX execution."""

from scoopjax.hand import HandParams

__version__ = "0.1.0"

__all__ = ["HandParams", "__version__"]
