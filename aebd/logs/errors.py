"""The one exception of :mod:`aebd.logs`: its message is a complete one-line explanation."""

from __future__ import annotations


class LogError(Exception):
    """A log that cannot be opened, written or used; ``str(exc)`` is one line for the user."""
