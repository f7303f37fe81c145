"""Mechanizations: the equations of ideal and of real operation and their integration schemes.

- :mod:`inslab.mechanization.schemes` — the explicit Runge-Kutta tableaux by name.
- :mod:`inslab.mechanization.orthodromic` — the system of the manual (orthodromic trihedron).
- :mod:`inslab.mechanization.numpy_twin` — a plain NumPy implementation of the same
  equations, the test oracle and benchmark baseline of the numba kernels.
"""
