"""structlog set-up for every ltlswarm process: JSON lines, one per event.

`configure_logging(level)` is called once by each command; actors bind their own id and
role (`actor_id`, `role`) so every line says who wrote it. Library code only logs.
"""

from __future__ import annotations

import logging
import sys
from typing import TextIO, cast

import structlog


class CurrentStderr:
    """Writes to whatever `sys.stderr` is at the time of each line (pytest swaps it per test)."""

    def write(self, text: str) -> int:
        return sys.stderr.write(text)

    def flush(self) -> None:
        sys.stderr.flush()


def configure_logging(level: str = "info", stream: TextIO | None = None) -> None:
    """JSON-lines logs at `level` (debug, info, warning, error) to `stream`.

    Without a stream, each line goes to the `sys.stderr` of the moment it is written.
    """
    numeric = logging.getLevelNamesMapping().get(level.upper())
    if numeric is None:
        raise ValueError(f"unknown log level {level!r}")
    structlog.configure(
        processors=[
            structlog.contextvars.merge_contextvars,
            structlog.processors.add_log_level,
            structlog.processors.TimeStamper(fmt="iso", utc=True),
            structlog.processors.format_exc_info,
            structlog.processors.JSONRenderer(),
        ],
        wrapper_class=structlog.make_filtering_bound_logger(numeric),
        logger_factory=structlog.PrintLoggerFactory(file=stream or cast(TextIO, CurrentStderr())),
        cache_logger_on_first_use=False,
    )
