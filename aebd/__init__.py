"""aebd: autonomous emergency braking daemon (TTC* partial and full braking)."""

from aebd.native import guard as _guard

__version__ = "0.1.0"

_guard()  # compiled modules only when they match their sources (aebd/native.py)
