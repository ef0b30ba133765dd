"""Numpy kernels: SE(3), planes and polygons, enveloping cylinders.

They know nothing of IFC; every function takes and returns plain arrays, with shapes in the
docstrings (``points: (n, 3) float``).
"""
