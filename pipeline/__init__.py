"""Informative path planning for an ice-capable research ship.

Hierarchical planning after Iskandar et al.: (i) a globally optimal path on a
collision-free graph, (ii) a smooth max-coverage split of the length budget
across the path's edges, (iii) per-edge clamped B-spline refinement with
CasADi + IPOPT. Scenario files in, verified route files out.
"""
__version__ = "0.1.0"
