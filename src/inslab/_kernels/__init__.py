"""Private numba kernels.

Everything here sees plain floats and float64 arrays in SI units and radians; units and
validation live at the boundary (:mod:`inslab.config`). Each kernel writes into caller
buffers and has a plain NumPy twin in :mod:`inslab.mechanization.numpy_twin` that the
tests compare it with.
"""
