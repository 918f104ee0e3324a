"""Waiting out a server's rate limit: a refused request is sent again later.

A server refuses an owner's requests beyond its rate with
``RESOURCE_EXHAUSTED`` / ``RATE_LIMITED``; such a request was never admitted,
so sending it again is safe, and a script that starts many runs at once
should see them all through rather than fail most of them. As in the Rust
client (``client/src/rate_limit.rs``): a jittered exponential backoff (0.1 s
doubling up to 5 s, each wait drawn in the upper half of it), never less than
the ``RetryInfo`` delay the server sends, until the next wait would pass the
client's ``rate_limit_wait``. Every wait is logged as a warning on the
``rmuq`` logger, which Python prints on stderr when nothing else handles it.
"""

from __future__ import annotations

import logging
import random
import time
from typing import Optional

import grpc

from . import _native

log = logging.getLogger("rmuq")

FIRST_DELAY = 0.1
MAX_DELAY = 5.0
DEFAULT_WAIT = 60.0
_DETAILS = "grpc-status-details-bin"


def _details(e: grpc.RpcError) -> bytes:
    return dict(e.trailing_metadata() or ()).get(_DETAILS, b"")


def rate_limited(e: grpc.RpcError) -> bool:
    """Whether a failed call is the server's rate-limit refusal."""
    return e.code() == grpc.StatusCode.RESOURCE_EXHAUSTED and _native.error_reason(_details(e)) == "RATE_LIMITED"


def delay(refusals: int, server_delay: Optional[float], jitter: float) -> float:
    """The wait after ``refusals`` refusals in a row, with ``jitter`` in [0, 1)."""
    backoff = min(FIRST_DELAY * 2 ** min(refusals, 16), MAX_DELAY)
    return max(backoff * (0.5 + 0.5 * jitter), server_delay or 0.0)


class Backoff:
    """The backoff of one request, from its first refusal on; ``budget``: seconds it may wait in all."""

    def __init__(self, budget: float) -> None:
        self.budget = budget
        self.started: Optional[float] = None
        self.refusals = 0

    def wait(self, e: grpc.RpcError) -> bool:
        """Sleeps before ``e``'s request is sent again and returns True; False
        (at once) when ``e`` is not the rate limit's or the wait would pass the budget."""
        if not rate_limited(e):
            return False
        if self.started is None:
            self.started = time.monotonic()
        waited = time.monotonic() - self.started
        server_delay = _native.retry_delay(_details(e))
        pause = delay(self.refusals, server_delay, random.random())
        if waited + pause > self.budget:
            return False
        self.refusals += 1
        log.warning(
            "the server limits this owner's request rate (RATE_LIMITED): waiting %.2f s before retrying "
            "(refusal %d, waited %.1f s of at most %.0f s)",
            pause,
            self.refusals,
            waited,
            self.budget,
        )
        time.sleep(pause)
        return True
