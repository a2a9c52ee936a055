"""ipoa: collision-free, smooth and efficient motions for serial arms by optimising
intermediate points (the IPOA algorithm of Chen et al. 2018), on Pinocchio and Coal.

Data flows one way::

    Arm + obstacles + start/goal -> Problem -> Fitness -> optimiser -> Plan (certified)

Example::

    import ipoa
    problem = ipoa.Problem("ipoa6", start=[-1.2, 0.5, -2.3, 0.3, 0.4, 0.0],
                           goal=[1.2, 0.9, -2.5, -0.3, -0.2, 0.5],
                           obstacles=[ipoa.Sphere([0.544, 0.0, 0.25], 0.05)], rod_radius=0.03)
    plan = ipoa.plan(problem, optimizer="cmaes", seed=0)
    print(plan.success, plan.message, plan.metrics.ee_path_length)
"""

from .errors import (
    CollisionError,
    InvalidInputError,
    IpoaError,
    JointLimitError,
    RobotLoadError,
    SceneFormatError,
    UnknownNameError,
    UnreachablePoseError,
)
from .io.scene import Scene, load_scene, scene_from_data
from .model.arm import Arm
from .model.capsules import Capsule, load_capsules
from .model.limits import KinematicLimits
from .model.obstacles import Box, Cylinder, Floor, Sphere
from .optimizers import CMAESOptions, GAOptions, History, optimizer_names
from .planning.certificate import Certificate, certify
from .planning.fitness import Fitness, FitnessTerms
from .planning.ik import PoseGoal, solve_pose
from .planning.metrics import MotionMetrics, measure_motion
from .planning.planner import plan, plan_with
from .planning.problem import Problem
from .planning.result import Plan, PlanMetrics
from .planning.settings import PlanSettings
from .planning.trajectory import Trajectory
from .robots.builtin import builtin_robot_names
from .robots.loading import load_arm

__version__ = "0.1.0"

_SUBMODULES = ("viewer", "verify", "experiments", "bench", "peers", "demo", "cli", "batch")


_LAZY = {"plan_many": "batch"}  # names whose module start-up need not pay for (process pools, tqdm)


def __getattr__(name: str):  # PEP 562: ``ipoa.viewer``, ``ipoa.plan_many`` etc. imported on first use
    import importlib

    if name in _SUBMODULES:
        return importlib.import_module(f".{name}", __name__)
    if name in _LAZY:
        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module 'ipoa' has no attribute {name!r}")


__all__ = [
    "Arm",
    "KinematicLimits",
    "load_arm",
    "Capsule",
    "load_capsules",
    "Certificate",
    "certify",
    "IpoaError",
    "InvalidInputError",
    "UnknownNameError",
    "JointLimitError",
    "CollisionError",
    "SceneFormatError",
    "RobotLoadError",
    "UnreachablePoseError",
    "Fitness",
    "FitnessTerms",
    "PoseGoal",
    "solve_pose",
    "MotionMetrics",
    "measure_motion",
    "Sphere",
    "Box",
    "Cylinder",
    "Floor",
    "GAOptions",
    "CMAESOptions",
    "History",
    "optimizer_names",
    "Plan",
    "PlanMetrics",
    "plan",
    "plan_with",
    "PlanSettings",
    "Problem",
    "builtin_robot_names",
    "Scene",
    "load_scene",
    "scene_from_data",
    "plan_many",
    "Trajectory",
    "__version__",
]
