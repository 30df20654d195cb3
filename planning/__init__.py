"""Grasp science, free of the simulator.

friction, curvature and quality import only numpy/scipy/trimesh (never Drake),
so the metric is usable and fast to import on its own.
"""
