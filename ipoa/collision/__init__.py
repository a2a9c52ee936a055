"""Collision: the clearance model the planner tracks (closed forms, batched), the reach
bounds that leave unreachable obstacles out, and the Coal reference checks.
"""
