"""What the linear models' references share: sampling a trajectory and its left limits.

The orthodromic :class:`inslab.errormodel.linear_equations.Reference` and the geographic
:class:`inslab.errormodel.geographic_linear.GeoReference` hold different states, but both are
frozen dataclasses of arrays with a common leading shape ``S`` (``()`` one time, ``(n,)`` a
trajectory), and both keep the left limits of the quantities that jump at a manoeuvre's start.
Each names its sampled fields in ``_SAMPLED`` and its (right limit, left limit) pairs in
``_LEFT``; this mixin does the rest, once.
"""
from __future__ import annotations

from dataclasses import replace
from typing import ClassVar

import numpy as np


class TrajectoryReference:
    """Mixin of the linear models' reference dataclasses (see the module's text)."""

    #: the fields sampled by :meth:`at` (arrays of leading shape S)
    _SAMPLED: ClassVar[tuple[str, ...]] = ()
    #: right-limit field -> its left-limit field (None: the quantity is continuous)
    _LEFT: ClassVar[dict[str, str]] = {}

    @property
    def shape(self) -> tuple:
        return np.shape(self.t)

    def __len__(self) -> int:
        return 1 if self.shape == () else self.shape[0]

    def at(self, i):
        """The reference at sample(s) ``i`` of a trajectory."""
        sampled = {name: getattr(self, name)[i] for name in self._SAMPLED}
        for left in self._LEFT.values():
            value = getattr(self, left)
            sampled[left] = None if value is None else value[i]
        return replace(self, **sampled)

    def left(self):
        """The reference with the left limits of the jumping quantities (itself when they
        are continuous)."""
        if all(getattr(self, left) is None for left in self._LEFT.values()):
            return self
        swapped = {right: getattr(self, left) for right, left in self._LEFT.items()}
        swapped.update({left: None for left in self._LEFT.values()})
        return replace(self, **swapped)
