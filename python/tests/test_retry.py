"""The clients' one retry rule (docs/server.md, "Errors"), as the Python client applies it.

The Rust client's copy (client/src/client.rs, `retryable`) is the same
table: UNAVAILABLE always; the codes a broken connection also produces only
when the server attached no reason; everything else never.
"""

import grpc
import pytest

from rmuq.client import _retryable


class Failed(grpc.RpcError):
    """A failed call as grpcio raises it: a code and the trailing metadata."""

    def __init__(self, code, reason=False):
        super().__init__()
        self._code = code
        self._trailers = (("grpc-status-details-bin", b"\x08\x03"),) if reason else ()

    def code(self):
        return self._code

    def trailing_metadata(self):
        return self._trailers


C = grpc.StatusCode


@pytest.mark.parametrize(
    "code, reason, retried",
    [
        (C.UNAVAILABLE, False, True),
        (C.UNAVAILABLE, True, True),  # the server's "later": shutting down, store failing
        (C.INTERNAL, False, True),  # the connection broke mid-call
        (C.INTERNAL, True, False),  # the server answered: the study's engine failed
        (C.UNKNOWN, False, True),
        (C.CANCELLED, False, True),
        (C.ABORTED, False, True),
        (C.DEADLINE_EXCEEDED, False, True),
        (C.DEADLINE_EXCEEDED, True, False),
        (C.INVALID_ARGUMENT, True, False),
        (C.NOT_FOUND, False, False),
        (C.PERMISSION_DENIED, True, False),
        (C.RESOURCE_EXHAUSTED, True, False),
        (C.UNAUTHENTICATED, False, False),
    ],
)
def test_the_retry_rule(code, reason, retried):
    assert _retryable(Failed(code, reason)) is retried
