"""One exception family for everything helidyn raises on purpose.

Every error that bad input can cause is a :class:`ModelError` (also a
``ValueError``) whose message names the offending field and its value, so that
the CLI can print it as one line and the web layer can map it to a 4xx answer in
one place.  Numerical trouble that is not the user's fault is a
:class:`ConvergenceError` (also a ``RuntimeError``).
"""

from __future__ import annotations

__all__ = ["ConvergenceError", "HelidynError", "ModelError"]


class HelidynError(Exception):
    """Base class of every error helidyn raises deliberately."""


class ModelError(HelidynError, ValueError):
    """Invalid input: a bad field value, an inconsistent or unsupported system.

    Parameters
    ----------
    message : str
        What is wrong, in one line.
    field : str, optional
        Dotted path of the offending field (``"gears[1].mass_kg"``), if any.
    value : object, optional
        The offending value.
    """

    def __init__(self, message: str, field: str | None = None, value: object = None) -> None:
        self.field = field
        self.value = value
        super().__init__(message)


class ConvergenceError(HelidynError, RuntimeError):
    """A numerical method did not reach the requested accuracy."""
