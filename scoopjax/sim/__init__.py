"""Simulated execution of scoop grasps: the SSG's MJCF, the paper's controller, C MuJoCo and MJX.

Public names: ``simulate``, ``simulate_batch``, ``SimResult``, ``ContactEvent``, ``SimScene``,
``ControllerConfig``, ``PhysicsConfig``, ``hand_mjcf``, ``scene_mjcf``, ``build_model``,
``plan_for``, ``box_plan``, ``agreement_plans``, ``render_keyframes``, ``render_video``.
"""

from scoopjax.sim.controller import ControllerConfig
from scoopjax.sim.mjcf import PhysicsConfig, hand_mjcf, scene_mjcf
from scoopjax.sim.rollout import (
    BACKENDS,
    agreement_plans,
    box_plan,
    build_model,
    plan_for,
    simulate,
    simulate_batch,
)
from scoopjax.sim.scene import SimScene
from scoopjax.sim.scoring import ContactEvent, SimResult

__all__ = [
    "BACKENDS",
    "ContactEvent",
    "ControllerConfig",
    "PhysicsConfig",
    "SimResult",
    "SimScene",
    "agreement_plans",
    "box_plan",
    "build_model",
    "hand_mjcf",
    "plan_for",
    "scene_mjcf",
    "simulate",
    "simulate_batch",
]
