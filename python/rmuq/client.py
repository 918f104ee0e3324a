"""A client of an rmuq server (the ``rmuq.v1.Studies`` service): the same calls as in-process.

``Client(address).run(study)`` queues the study, follows its watch stream to
the end (reopening the stream from the next step if the connection drops, so
no step is lost or repeated) and returns the same :class:`rmuq.Result` as
:func:`rmuq.run`, bit for bit. A study is turned into its ``rmuq.v1.Study``
message by the core's own conversion (in the extension), so a refused field
is named before anything is sent, in the same words as in-process; a
server's ``INVALID_ARGUMENT`` is raised as :class:`rmuq.InvalidStudy` with
the fields its details carry.

``create``, ``get``, ``list`` and ``cancel`` return :class:`rmuq.StudyInfo`
(the state by name: ``"queued"``, ``"running"``, ...). Queueing a study
logs its work (sample-steps, and the time the server expects its run to
take) on the ``rmuq`` logger at INFO.

Addresses: ``unix:///path/to/socket`` (the caller is known by its
operating-system user: no token), ``https://host:port`` (TLS) and
``http://host:port`` or ``host:port`` (plaintext TCP, loopback only when a
token is sent). A TCP server needs a bearer token, sent as ``authorization:
Bearer <token>`` on every call (see :class:`Client` for where it is read).

A call the server's rate limit refuses (``RATE_LIMITED``) is sent again
after a jittered exponential backoff, never sooner than the delay the server
asks for, for at most ``rate_limit_wait`` seconds (60 by default); each wait
is a warning on the ``rmuq`` logger (``rmuq._rate_limit``).
"""

from __future__ import annotations

import logging
from array import array
import os
import time
from collections.abc import Iterator, Mapping, Sequence
from typing import Any, Optional

import grpc

from . import _native
from ._proto import StudiesStub, enum_name, message
from ._rate_limit import DEFAULT_WAIT, Backoff
from .errors import EngineError, InvalidStudy, StudyError
from .local import Evaluation, encode_designs, evaluation, failed
from .record import StudyInfo, state_number
from .result import Result, from_columns
from .study import StudyLike, to_json

log = logging.getLogger("rmuq")

def _local_sockets() -> list[str]:
    """The sockets of a local server, as the CLI looks for them: the user's own, then the system service's."""
    runtime = os.environ.get("XDG_RUNTIME_DIR")
    if runtime and os.path.isabs(runtime):
        own = os.path.join(runtime, "rmuq", "rmuq.sock")
    else:
        own = os.path.join(os.environ.get("TMPDIR", "/tmp"), f"rmuq-{os.geteuid()}", "rmuq.sock")
    return [own, "/run/rmuq/rmuq.sock"]


def default_server() -> str:
    """``unix://`` and the first local socket that exists (else the user's own)."""
    sockets = _local_sockets()
    return "unix://" + next((p for p in sockets if os.path.exists(p)), sockets[0])


DEFAULT_SERVER: Optional[str] = None
"""No fixed address: a Client without one dials the local socket (:func:`default_server`)."""

# The retry rule of every rmuq client (docs/server.md, "Errors"): UNAVAILABLE
# always (the server says "later": shutting down, or its store failing); the
# codes below only without a reason attached, since then the connection
# failed, not the request. A reason (google.rpc.ErrorInfo in the
# grpc-status-details-bin trailer) means the server answered, and asking
# again gets the same answer.
_TRANSPORT_CODES = (
    grpc.StatusCode.UNKNOWN,
    grpc.StatusCode.INTERNAL,
    grpc.StatusCode.CANCELLED,
    grpc.StatusCode.ABORTED,
    grpc.StatusCode.DEADLINE_EXCEEDED,
)
_DETAILS = "grpc-status-details-bin"


def _retryable(e: grpc.RpcError) -> bool:
    """Whether a failed call is worth sending again (the rule above)."""
    if e.code() == grpc.StatusCode.UNAVAILABLE:
        return True
    if e.code() not in _TRANSPORT_CODES:
        return False
    trailers = e.trailing_metadata() or ()
    return not any(key == _DETAILS for key, _ in trailers)


def _error(e: grpc.RpcError) -> StudyError:
    """The exception for a refused call: InvalidStudy when the details name fields."""
    code = e.code()
    details = dict(e.trailing_metadata() or ()).get(_DETAILS, b"")
    if code == grpc.StatusCode.INVALID_ARGUMENT:
        fields = _native.field_errors(code.value[0], e.details() or "", details)
        if fields:
            return InvalidStudy(fields)
    return StudyError(code.name, e.details() or "")


def _study_error(status) -> StudyError:
    """The exception for a study that ended without a summary (its
    ``google.rpc.Status``): EngineError when the engine failed."""
    if _native.error_reason(status.SerializeToString()) == "ENGINE_FAILED":
        return EngineError(status.message)
    return StudyError(_code_name(status.code), status.message)


def _code_name(value: int) -> str:
    for code in grpc.StatusCode:
        if code.value[0] == value:
            return code.name
    return grpc.StatusCode.UNKNOWN.name


def _influence(summary) -> dict[str, tuple[bytes, bytes]]:
    """Each series' samples' influence a server kept in a summary (an
    ``rmuq.v1.Summary``), as the buffers an in-process evaluation gives."""
    found = {}
    for s in summary.series:
        if s.HasField("influence"):
            name = enum_name("rmuq.v1.Series", s.series).removeprefix("SERIES_").lower()
            found[name] = (
                array("d", s.influence.mean).tobytes(),
                array("d", s.influence.std).tobytes(),
            )
    return found


def _name(study_id: str) -> str:
    study_id = str(study_id)
    return study_id if study_id.startswith("studies/") else f"studies/{study_id}"


def _read_token(path: Optional[str]) -> Optional[str]:
    if not path:
        return None
    with open(path) as f:
        token = f.readline().strip()
    if not token:
        raise ValueError(f"the token file {path} is empty")
    return token


def _channel(server: str, token: Optional[str], tls_ca: Optional[str]) -> tuple[grpc.Channel, list]:
    """The channel to ``server`` and the metadata every call carries (the bearer token on TCP)."""
    if server.startswith("unix:"):
        # grpcio would put the socket path in the HTTP/2 :authority, which is no host name.
        return grpc.insecure_channel(server, options=[("grpc.default_authority", "localhost")]), []
    scheme, _, target = server.rpartition("://")
    metadata = [("authorization", f"Bearer {token}")] if token else []
    if scheme == "https":
        roots = None
        if tls_ca:
            with open(tls_ca, "rb") as f:
                roots = f.read()
        return grpc.secure_channel(target, grpc.ssl_channel_credentials(root_certificates=roots)), metadata
    if scheme not in ("", "http"):
        raise ValueError(f"unknown scheme in {server!r}: use unix://, https:// or http://")
    host = target.rsplit(":", 1)[0].strip("[]")
    if token and host not in ("127.0.0.1", "::1", "localhost") and not host.startswith("127."):
        raise ValueError(f"a token is never sent in plaintext to another machine ({host}); use https://")
    return grpc.insecure_channel(target), metadata


class Client:
    """A connection to one rmuq server.

    ``address``: ``unix:///path`` (a local server; it knows the caller by
    its operating-system user, no token), ``https://host:port`` (TLS) or
    ``http://127.0.0.1:port`` (plaintext, loopback only); ``None``: the local
    socket (:func:`default_server`). A TCP server needs a bearer token:
    ``token``, else the first line of ``token_file`` or ``$RMUQ_TOKEN_FILE``,
    else ``$RMUQ_TOKEN``. ``owner``, when given, is sent as ``x-rmuq-owner``
    and must name the caller (the server refuses anyone else). ``timeout``:
    the deadline of each unary call, seconds. ``tls_ca`` (else
    ``$RMUQ_TLS_CA``): a PEM file of the CA that signed an https server's
    certificate, trusted instead of the system's roots. ``rate_limit_wait``:
    the seconds one call may wait out the server's rate limit before its
    refusal is raised (0: raised at once).
    """

    def __init__(
        self,
        address: Optional[str] = DEFAULT_SERVER,
        token: Optional[str] = None,
        owner: Optional[str] = None,
        timeout: float = 30.0,
        token_file: Optional[str] = None,
        tls_ca: Optional[str] = None,
        rate_limit_wait: float = DEFAULT_WAIT,
    ) -> None:
        if not 0 <= rate_limit_wait <= 3600:
            raise ValueError(f"rate_limit_wait: must be in [0, 3600] seconds (got {rate_limit_wait})")
        self.address = address or default_server()
        self.timeout = timeout
        self.rate_limit_wait = rate_limit_wait
        token = token or _read_token(token_file or os.environ.get("RMUQ_TOKEN_FILE")) or os.environ.get("RMUQ_TOKEN")
        self._channel, metadata = _channel(self.address, token, tls_ca or os.environ.get("RMUQ_TLS_CA"))
        if owner:
            metadata.append(("x-rmuq-owner", owner))
        self._metadata = tuple(metadata)
        self._stub = StudiesStub(self._channel)

    def close(self) -> None:
        """Closes the connection."""
        self._channel.close()

    def __enter__(self) -> "Client":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def _call(self, method, request, timeout: Optional[float] = None):
        backoff = Backoff(self.rate_limit_wait)
        while True:
            try:
                return method(request, timeout=timeout or self.timeout, metadata=self._metadata)
            except grpc.RpcError as e:
                if not backoff.wait(e):
                    raise _error(e) from None

    def create(self, study: StudyLike, priority: int = 0, request_id: str = "") -> StudyInfo:
        """Queues ``study``; returns its :class:`StudyInfo` (state ``"queued"``), whose
        ``sample_steps`` and ``estimated_seconds`` tell its work, as the log does."""
        Study = message("rmuq.v1.Study")
        request = message("rmuq.v1.CreateStudyRequest")(
            study=Study.FromString(_native.study_to_proto(to_json(study))), priority=priority, request_id=request_id
        )
        info = StudyInfo.of(self._call(self._stub.CreateStudy, request))
        log.info("queued %s: %s", info.name, info.work())
        return info

    def get(self, study_id: str) -> StudyInfo:
        """One study."""
        return StudyInfo.of(self._call(self._stub.GetStudy, message("rmuq.v1.GetStudyRequest")(name=_name(study_id))))

    def list(self, state: Optional[str] = None, owner: str = "") -> list[StudyInfo]:
        """Every study (all pages), newest first; ``state`` is one of :data:`rmuq.STATES`
        (``"succeeded"``; any case), ``owner`` an owner's name."""
        number = 0 if state is None else state_number(state)
        studies, token = [], ""
        while True:
            request = message("rmuq.v1.ListStudiesRequest")(page_token=token, state=number, owner=owner)
            page = self._call(self._stub.ListStudies, request)
            studies.extend(StudyInfo.of(r) for r in page.studies)
            if not page.next_page_token:
                return studies
            token = page.next_page_token

    def cancel(self, study_id: str) -> StudyInfo:
        """Cancels a queued or running study; returns it as it is now."""
        request = message("rmuq.v1.CancelStudyRequest")(name=_name(study_id))
        return StudyInfo.of(self._call(self._stub.CancelStudy, request))

    def delete(self, study_id: str) -> None:
        """Deletes a finished study and its statistics."""
        self._call(self._stub.DeleteStudy, message("rmuq.v1.DeleteStudyRequest")(name=_name(study_id)))

    def watch(self, study_id: str, from_step: int = 0, timeout: Optional[float] = None, retries: int = 8) -> Iterator:
        """Yields ``rmuq.v1.WatchStudyResponse`` events until the summary (or raises
        StudyError on the study's error, EngineError when the engine failed).
        A dropped connection is reopened from the next step."""
        deadline = None if timeout is None else time.monotonic() + timeout
        next_step, failures, snapshot_seen = from_step, 0, False
        backoff = Backoff(self.rate_limit_wait)
        Request = message("rmuq.v1.WatchStudyRequest")
        while True:
            remaining = None if deadline is None else max(deadline - time.monotonic(), 0.001)
            request = Request(name=_name(study_id), from_step=next_step)
            try:
                for event in self._stub.WatchStudy(request, timeout=remaining, metadata=self._metadata):
                    failures = 0
                    backoff = Backoff(self.rate_limit_wait)
                    kind = event.WhichOneof("event")
                    if kind == "snapshot":
                        if snapshot_seen:
                            continue
                        snapshot_seen = True
                    elif kind == "window":
                        steps = [s for s in event.window.steps if s.step >= next_step]
                        if not steps:
                            continue
                        if steps[0].step != next_step:
                            raise StudyError("DATA_LOSS", f"the server skipped steps {next_step}..{steps[0].step}")
                        del event.window.steps[:]
                        event.window.steps.extend(steps)
                        next_step = steps[-1].step + 1
                    elif kind == "error":
                        raise _study_error(event.error)
                    yield event
                    if kind == "summary":
                        return
                failure = StudyError("UNAVAILABLE", "the stream ended early")
            except grpc.RpcError as e:
                if backoff.wait(e):
                    continue
                if not _retryable(e):
                    raise _error(e) from None
                failure = _error(e)
            failures += 1
            if failures > retries:
                raise failure
            time.sleep(min(0.1 * 2**failures, 3.0))

    def run(self, study: StudyLike, timeout: Optional[float] = None) -> Result:
        """Creates the study, waits for it and returns its Result (as :func:`rmuq.run` does
        in-process). ``timeout`` bounds the whole run, seconds."""
        deadline = None if timeout is None else time.monotonic() + timeout
        record = self.create(study)
        columns, summary, _ = self._follow(record, True, deadline)
        return from_columns(columns, summary, record.name.removeprefix("studies/"))

    def result(self, study_id: str, timeout: Optional[float] = None) -> Result:
        """The Result of a study already created (waiting for it to finish),
        e.g. one design's study of an evaluation after a reconnect."""
        deadline = None if timeout is None else time.monotonic() + timeout
        record = self.get(study_id)
        columns, summary, _ = self._follow(record, True, deadline)
        return from_columns(columns, summary, record.name.removeprefix("studies/"))

    def evaluate(
        self,
        study: StudyLike,
        designs: Sequence[Mapping[str, Any]],
        full: bool = False,
        timeout: Optional[float] = None,
        priority: int = 0,
        request_id: str = "",
    ) -> list[Evaluation]:
        """:func:`rmuq.evaluate` on the server: one ``CreateEvaluation`` request
        queues a study per design (the base study with the design's fields
        set, on its seed), then each is followed to its summary (with every
        window when ``full``). The numbers are those of the in-process batch,
        bit for bit. A bad design is refused by the server before anything is
        queued, as :class:`rmuq.InvalidStudy` naming ``designs[k].field``.
        ``timeout`` bounds the whole batch, seconds; ``request_id`` makes a
        repeat return the same studies. Each Evaluation's ``result.id`` (with
        ``full``) names its study. A design whose study failed (in the
        engine: ``"the engine failed: ..."``) carries the error
        (``Evaluation.error``, objective ``inf``) as in-process; anything
        else (a cancelled study, the server gone) raises."""
        deadline = None if timeout is None else time.monotonic() + timeout
        designs, encoded = encode_designs(designs)
        Study, Design, Override = (message(f"rmuq.v1.{n}") for n in ("Study", "Design", "Override"))
        request = message("rmuq.v1.CreateEvaluationRequest")(
            study=Study.FromString(_native.study_to_proto(to_json(study))),
            designs=[Design(overrides=[Override(field=f, value=v) for f, v in d]) for d in encoded],
            priority=priority,
            request_id=request_id,
        )
        records = [StudyInfo.of(r) for r in self._call(self._stub.CreateEvaluation, request).studies]
        work = sum(r.sample_steps for r in records)
        seconds = [r.estimated_seconds for r in records]
        told = "" if None in seconds else f", about {sum(seconds):.3g} s of runs at the server's measured rate"
        log.info("queued %d designs: %d sample-steps%s", len(records), work, told)
        out = []
        for design, record in zip(designs, records):
            try:
                columns, summary, influence = self._follow(record, full, deadline)
            except StudyError as e:
                # The watch ends with the study's error as it ends with a lost
                # connection: the record tells the two apart.
                if self.get(record.name).state != "failed":
                    raise
                out.append(failed(design, e.message))
                continue
            result = from_columns(columns, summary, record.name.removeprefix("studies/")) if full else None
            out.append(evaluation(design, summary, result, influence))
        return out

    def _follow(self, record, windows: bool, deadline: Optional[float]):
        """Watches a created study to its end; returns its columns, its
        summary (JSON text) and its samples' influence (a study run until
        precise: each series' ``(mean, std)`` buffers, as in process).
        Without ``windows`` the watch starts after the last step, so only
        the summary comes, and the columns are None."""
        remaining = None if deadline is None else max(deadline - time.monotonic(), 0.001)
        kept, summary, metrics, influence = [], None, list(record.metrics), {}
        from_step = 0 if windows else record.total_steps
        for event in self.watch(record.name, from_step=from_step, timeout=remaining):
            kind = event.WhichOneof("event")
            if kind == "snapshot":
                metrics = list(event.snapshot.metrics)
            elif kind == "window":
                kept.append(event.window.SerializeToString())
            elif kind == "summary":
                summary = _native.summary_from_proto(event.summary.SerializeToString())
                influence = _influence(event.summary)
        return (_native.windows_from_proto(kept, metrics) if windows else None), summary, influence
