"""Planning: quintic trajectories, the problem, the fitness, the optimiser loop, the
continuous-time certificate, metrics, the plan, and inverse kinematics for pose goals.

Data flows one way: ``Problem -> Fitness -> optimiser -> Trajectory -> certificate -> Plan``.
"""
