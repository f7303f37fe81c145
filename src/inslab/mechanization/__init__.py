"""Mechanizations: the simulated systems, their equations of ideal and real operation and the
integration schemes (docs/architecture.md).

- :mod:`inslab.mechanization.contract` — what a system provides (state layouts, initial
  states, a stepper over its kernels, output columns).
- :mod:`inslab.mechanization.systems` — the registry ``SYSTEMS`` (``[system] kind``).
- :mod:`inslab.mechanization.orthodromic` — the manual's system (orthodromic trihedron);
  kernels :mod:`inslab._kernels.twin` (and :mod:`inslab._kernels.exact_platform` for
  ``[model] platform = "exact"``), NumPy twin :mod:`inslab.mechanization.numpy_twin`.
- :mod:`inslab.mechanization.geographic` — an INS of the I-21 type (geographic trihedron,
  azimuth correction U sin phi + V_E tg phi / R), for the manual's task 7; kernel
  :mod:`inslab._kernels.geographic`, NumPy twin :mod:`inslab.mechanization.geographic_numpy`.
- :mod:`inslab.mechanization.common` — what every run shares (Earth vectors, step grid).
- :mod:`inslab.mechanization.schemes` — the explicit Runge-Kutta tableaux by name.
- :mod:`inslab.mechanization.numpy_grid` — the NumPy twins' own tableaux and step grid (they
  share no code with the kernels).
"""
