"""The instructor's side of the laboratory work (docs/instructor.md).

- :mod:`inslab.instructor.variants`: one assignment per student (the factor of task 1 and its
  value, the latitude, the motion, the accuracy figure of task 2, the language), drawn from a
  seed and the instructor's ranges; each is a scenario TOML that :func:`inslab.load_scenario`
  reads.
- :mod:`inslab.instructor.answers`: the quantities a student reports for each task, their
  answer key computed with inslab's own models, and the tolerance of each.
- :mod:`inslab.instructor.checking`: a student's numbers checked against the key, with the
  typical mistake named (a wrong unit, a factor of 2 or 2π, a sign).
- :mod:`inslab.instructor.store`: the class folder (variants, key, HMAC tokens) and the SQLite
  file of the checks.
- :mod:`inslab.instructor.sheets`: the one-page sheet of a variant (HTML and PDF, EN and RU).
"""
from __future__ import annotations

from inslab._exceptions import ConfigError


class InstructorError(ConfigError):
    """A user mistake on the instructor's side (a bad range, an unknown answer key, a missing
    class folder): one message, exit code 2 on the command line (a :class:`ConfigError`, which
    ``inslab.cli.run_cli`` reports), HTTP 422/404 in the lab (``status``)."""

    def __init__(self, message: str, status: int = 422):
        super().__init__(None, message=message)
        self.message = message
        self.status = status
