"""The arm model: capsules, obstacles, kinematic limits, chain kinematics, capsule fitting
to a URDF's collision geometry, self-collision pairs, and :class:`~ipoa.model.arm.Arm`.

Built on Pinocchio; imports only the layers below (kernels, validation, errors).
"""
