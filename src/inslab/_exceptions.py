"""The package's user-facing errors.

:class:`ConfigError` (a scenario that cannot be used) is shared by :mod:`inslab.units` and
:mod:`inslab.config`; it lives in its own module so that both can import it without a cycle
(its public name is :class:`inslab.config.ConfigError`). :class:`BudgetError` (a run refused
before any work because of a resource limit) and :class:`NumericalError` (a run whose state
stopped being finite) are raised by :mod:`inslab.simulation`. Each carries the exit code the
command line uses (``exit_code``; docs/robustness.md).
"""
from __future__ import annotations

import json

#: marker for "no value" (a missing key, a file that could not be read)
MISSING = object()


def show_value(value) -> str:
    """A value as it would be written in TOML-ish form for an error message.

    Strings get double quotes (``"5 m"``), numbers and lists their JSON form, anything else
    its ``repr``.
    """
    try:
        return json.dumps(value, ensure_ascii=False)
    except (TypeError, ValueError):
        return repr(value)


class ConfigError(ValueError):
    """A scenario configuration that cannot be used.

    Parameters
    ----------
    key : str or None
        Dotted path of the offending entry, e.g. ``"errors.accel_bias[1]"`` (None when the
        problem is with the whole source, such as an unreadable file).
    value : object, optional
        The offending value as written (omit when there is none, e.g. a missing key).
    expected : str, optional
        What would have been accepted, e.g. ``'an acceleration (e.g. "100 ug")'``.
    got : str, optional
        What the value turned out to be, e.g. ``"a length"``.
    hint : str, optional
        Appended to the standard message, e.g. ``'; did you mean "WGS84"?'``.
    message : str, optional
        A complete message replacing the standard ``key = value: expected ..., got ...``.
    path : str, optional
        The scenario file the entry came from; prefixed to the message.

    Attributes
    ----------
    key, value, expected, got, path
        As given. ``value`` is :data:`MISSING` when there is none.

    Examples
    --------
    >>> str(ConfigError("errors.accel_bias[1]", "5 m",
    ...                 'an acceleration (e.g. "100 ug")', got="a length"))
    'errors.accel_bias[1] = "5 m": expected an acceleration (e.g. "100 ug"), got a length'
    """

    exit_code = 2

    def __init__(self, key, value=MISSING, expected: str = "", *, got: str | None = None,
                 hint: str = "", message: str | None = None, path: str | None = None):
        self.key = key
        self.value = value
        self.expected = expected
        self.got = got
        self.hint = hint
        self.path = path
        self._message = message
        super().__init__(self._render())

    def _render(self) -> str:
        if self._message is not None:
            text = self._message
        else:
            head = self.key if self.key is not None else "scenario"
            if self.value is not MISSING:
                head = f"{head} = {show_value(self.value)}"
            text = f"{head}: expected {self.expected}" if self.expected else head
            if self.got:
                text += f", got {self.got}"
            text += self.hint
        if self.path is not None:
            text = f"{self.path}: {text}"
        return text

    def with_path(self, path) -> "ConfigError":
        """A copy of this error that names the scenario file ``path``."""
        err = ConfigError(self.key, self.value, self.expected, got=self.got,
                          hint=self.hint, message=self._message, path=str(path))
        return err

    def __str__(self) -> str:
        return self._render()


class BudgetError(ValueError):
    """A run refused before any work because it would exceed a resource limit.

    The message gives the figures (steps, output rows, memory, the limit) and the keys or
    options that change them. The command line reports it with exit code 2.

    Attributes
    ----------
    figures : dict
        The estimated budget (``n_steps``, ``n_out``, ``members``, ``bytes``, ``seconds``)
        and the ``limit`` that was exceeded.
    """

    exit_code = 2

    def __init__(self, message: str, figures: dict | None = None):
        super().__init__(message)
        self.figures = dict(figures or {})


class NumericalError(ArithmeticError):
    """A run whose state stopped being finite (or whose outputs are not finite).

    Nothing computed after that point is a result; the command line reports it with exit
    code 3 and writes nothing.

    Attributes
    ----------
    t_s : float or None
        Time of the first non-finite output sample, or the end of the chunk of steps in
        which the state became non-finite [s].
    quantity : str or None
        The first non-finite quantity (a state component or an output column).
    cause : str
        The likely cause, in words.
    """

    exit_code = 3

    def __init__(self, message: str, *, t_s: float | None = None, quantity: str | None = None,
                 cause: str = ""):
        super().__init__(message)
        self.t_s = t_s
        self.quantity = quantity
        self.cause = cause


#: exit code of each user-facing error class (the command line maps exceptions through it)
EXIT_CODES = {ConfigError: 2, BudgetError: 2, NumericalError: 3}
