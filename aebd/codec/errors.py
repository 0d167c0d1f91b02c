"""The one error type of the codec."""

from __future__ import annotations


class CodecError(ValueError):
    """A DBC that cannot be used, or a message that cannot be encoded; one-line message."""
