"""Mechanizations: the equations of ideal and of real operation and their integration schemes.

- :mod:`inslab.mechanization.schemes` — the explicit Runge-Kutta tableaux by name.
- :mod:`inslab.simulation` — the system of the manual (orthodromic trihedron); its kernels
  are in :mod:`inslab._kernels.twin`.
- :mod:`inslab.mechanization.numpy_twin` — a plain NumPy implementation of the same
  equations, the test oracle and benchmark baseline of the numba kernels.
- :mod:`inslab.mechanization.geographic` — an INS of the I-21 type (geographic trihedron,
  azimuth correction U sin phi + V_E tg phi / R), for the manual's task 7; its NumPy twin is
  :mod:`inslab.mechanization.geographic_numpy`.
"""
