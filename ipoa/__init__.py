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

from .arm import Arm, KinematicLimits, load_arm
from .batch import plan_many
from .capsules import Capsule, load_capsules
from .certificate import Certificate, certify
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
from .fitness import Fitness, FitnessTerms
from .ik import PoseGoal, solve_pose
from .metrics import MotionMetrics, measure_motion
from .obstacles import Box, Cylinder, Floor, Sphere
from .optimizers import CMAESOptions, GAOptions, History, optimizer_names
from .plan import Plan, PlanMetrics
from .planner import plan
from .problem import Problem
from .robots import builtin_robot_names
from .scene import Scene, load_scene, scene_from_data
from .trajectory import Trajectory

__version__ = "0.1.0"

_SUBMODULES = ("viewer", "verify", "experiments", "bench", "peers", "ik", "dh", "robots", "kinematics", "clearance", "capsule_fit", "batch")


def __getattr__(name: str):  # PEP 562: ``ipoa.viewer`` etc. without importing meshcat up front
    if name in _SUBMODULES:
        import importlib

        return importlib.import_module(f".{name}", __name__)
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
    "Problem",
    "builtin_robot_names",
    "Scene",
    "load_scene",
    "scene_from_data",
    "plan_many",
    "Trajectory",
    "__version__",
]
