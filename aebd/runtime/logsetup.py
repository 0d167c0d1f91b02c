"""Logging to stderr, journald-friendly: ``LEVEL message`` lines.

Under systemd (``$JOURNAL_STREAM`` set: stderr goes to the journal, which stamps every
line itself) lines carry no timestamp; on a terminal they start with the monotonic-ish
wall time. Reading ``$JOURNAL_STREAM`` is systemd's protocol for exactly this decision.
"""

from __future__ import annotations

import logging
import os
import sys
from collections.abc import Mapping
from typing import TextIO

_LEVELS = {
    "debug": logging.DEBUG,
    "info": logging.INFO,
    "warning": logging.WARNING,
    "error": logging.ERROR,
}


def setup_logging(
    level: str = "info", environ: Mapping[str, str] | None = None, stream: TextIO | None = None
) -> logging.Logger:
    """Configure the ``aebd`` logger (idempotent) and quieten python-can's own warnings."""
    env = os.environ if environ is None else environ
    under_journal = bool(env.get("JOURNAL_STREAM"))
    fmt = (
        "%(levelname)s %(message)s" if under_journal else ("%(asctime)s %(levelname)s %(message)s")
    )
    logger = logging.getLogger("aebd")
    for handler in list(logger.handlers):
        logger.removeHandler(handler)
    handler = logging.StreamHandler(stream if stream is not None else sys.stderr)
    handler.setFormatter(logging.Formatter(fmt))
    logger.addHandler(handler)
    logger.setLevel(_LEVELS.get(level, logging.INFO))
    logger.propagate = False
    # python-can logs e.g. "... was not properly shut down" at WARNING after a failed open.
    logging.getLogger("can").setLevel(logging.ERROR)
    return logger


def set_level(level: str) -> None:
    logging.getLogger("aebd").setLevel(_LEVELS.get(level, logging.INFO))
