"""A small client of the rmuq.v1.Studies service: run a study, get its numbers.

``run(study)`` is the one call a design-optimisation loop needs: it queues
the study, follows its watch stream to the end (reopening the stream from
the next step if the connection drops, so no step is lost or repeated) and
returns the per-step statistics as plain lists.
"""

import os
import time

import grpc

from . import _stubs
from .study import to_message

study_pb2, stats_pb2, studies_pb2, studies_pb2_grpc = _stubs.load()

def _local_sockets():
    """The sockets of a local server, as the CLI looks for them: the user's own, then the system service's."""
    runtime = os.environ.get("XDG_RUNTIME_DIR")
    if runtime and os.path.isabs(runtime):
        own = os.path.join(runtime, "rmuq", "rmuq.sock")
    else:
        own = os.path.join(os.environ.get("TMPDIR", "/tmp"), f"rmuq-{os.geteuid()}", "rmuq.sock")
    return [own, "/run/rmuq/rmuq.sock"]


def default_server():
    """``unix://`` and the first local socket that exists (else the user's own)."""
    sockets = _local_sockets()
    return "unix://" + next((p for p in sockets if os.path.exists(p)), sockets[0])


DEFAULT_SERVER = None  # the local socket, found when a Client is made
STATISTICS = ("mean", "std", "min", "max", "p05", "p50", "p95")
SERIES = {
    stats_pb2.SERIES_NOMINAL: "nominal",
    stats_pb2.SERIES_PARAMETRIC: "parametric",
    stats_pb2.SERIES_RANDOM_MATRIX: "random_matrix",
}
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
_DETAILS_KEY = "grpc-status-details-bin"


def _retryable(e):
    """Whether a failed call is worth sending again (the rule above)."""
    if e.code() == grpc.StatusCode.UNAVAILABLE:
        return True
    if e.code() not in _TRANSPORT_CODES:
        return False
    trailers = e.trailing_metadata() or ()
    return not any(key == _DETAILS_KEY for key, _ in trailers)


class StudyError(Exception):
    """A refused request or a study that failed or was cancelled: the gRPC code and the server's message."""

    def __init__(self, code, message):
        super().__init__(f"{code}: {message}")
        self.code = code
        self.message = message


def _error(e):
    return StudyError(e.code().name, e.details())


class SeriesResult:
    """Per-step statistics of one series: ``stats[metric][statistic]`` is a list over steps
    (None where no sample was running); ``n`` and ``lost`` count samples per step.
    ``metrics`` names the metrics, in the server's order (the study's mechanism's)."""

    def __init__(self, metrics):
        self.metrics = tuple(metrics)
        self.n = []
        self.lost = []
        self.redraws = []
        self.stats = {m: {s: [] for s in STATISTICS} for m in self.metrics}

    def mean(self, metric):
        return self.stats[metric]["mean"]

    def std(self, metric):
        return self.stats[metric]["std"]

    def _add(self, step):
        self.n.append(step.n)
        self.lost.append(step.lost)
        self.redraws.append(step.redraws)
        has = step.HasField("stats")
        if has and len(step.stats.metrics) != len(self.metrics):
            raise StudyError("DATA_LOSS", f"expected {len(self.metrics)} metrics, got {len(step.stats.metrics)}")
        for i, metric in enumerate(self.metrics):
            summary = step.stats.metrics[i] if has else None
            for s in STATISTICS:
                self.stats[metric][s].append(getattr(summary, s) if has else None)


class Result:
    """A finished study: ``t`` and ``steps`` per step, ``series[name]``
    (``nominal``, ``parametric``, ``random_matrix``), ``metrics`` (the names
    of the reported metrics, from the study record), ``sigma`` (the
    dispersions per step, when the random-matrix series ran) and ``summary``
    (the end-of-study summary as a dict, as in summary.json)."""

    def __init__(self, study_id, metrics):
        self.id = study_id
        self.metrics = tuple(metrics)
        self.steps = []
        self.t = []
        self.series = {}
        self.sigma = None
        self.summary = None

    def _add(self, window):
        for step in window.steps:
            self.steps.append(step.step)
            self.t.append(step.t)
            for s in step.series:
                self.series.setdefault(SERIES[s.series], SeriesResult(self.metrics))._add(s)
            if step.HasField("sigma"):
                if self.sigma is None:
                    self.sigma = {k: [] for k in ("sigma_m", "sigma_c", "sigma_e", "clamped")}
                for k in self.sigma:
                    self.sigma[k].append(getattr(step.sigma, k))

    def integral(self, series, metric="e_x", statistic="mean"):
        """Trapezoidal integral over t of one statistic (steps with no sample running are skipped)."""
        points = [(t, y) for t, y in zip(self.t, self.series[series].stats[metric][statistic]) if y is not None]
        return sum(0.5 * (t1 - t0) * (y0 + y1) for (t0, y0), (t1, y1) in zip(points, points[1:]))


def _summary_dict(s):
    return {
        "seed": s.seed,
        "steps": s.steps,
        "series": [
            {
                "series": SERIES[x.series],
                "samples": x.samples,
                "final_e_x_mean": x.final_e_x_mean if x.HasField("final_e_x_mean") else None,
                "final_e_x_std": x.final_e_x_std if x.HasField("final_e_x_std") else None,
                "final_e_phi_mean": x.final_e_phi_mean if x.HasField("final_e_phi_mean") else None,
                "final_e_phi_std": x.final_e_phi_std if x.HasField("final_e_phi_std") else None,
                "e_x_mean_integral": x.e_x_mean_integral,
                "lost": x.lost,
                "redraws": x.redraws,
            }
            for x in s.series
        ],
        "clamped": s.clamped,
        "sample_steps": s.sample_steps,
        "wall_seconds": s.wall_seconds,
        "sample_steps_per_second": s.sample_steps_per_second,
    }


def _name(study_id):
    study_id = str(study_id)
    return study_id if study_id.startswith("studies/") else f"studies/{study_id}"


def _read_token(path):
    if not path:
        return None
    with open(path) as f:
        token = f.readline().strip()
    if not token:
        raise ValueError(f"the token file {path} is empty")
    return token


def _channel(server, token, tls_ca):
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
    """A connection to one rmuq server. ``timeout`` is the deadline of each unary call, in seconds."""

    def __init__(self, server=DEFAULT_SERVER, owner=None, timeout=30.0, token=None, token_file=None, tls_ca=None):
        """``server`` is ``unix:///path`` (a local server; it knows you by your OS user), ``https://host:port``
        (TLS) or ``http://127.0.0.1:port`` (plaintext, loopback only); default: the local socket. A TCP server
        needs a token: ``token``, else the first line of ``token_file`` or ``$RMUQ_TOKEN_FILE``, else
        ``$RMUQ_TOKEN``. ``tls_ca`` (else ``$RMUQ_TLS_CA``) is a PEM file of the CA that signed an https
        server's certificate. ``owner``, when given, must name the caller: the server refuses anyone else."""
        self.server = server or default_server()
        self.timeout = timeout
        token = token or _read_token(token_file or os.environ.get("RMUQ_TOKEN_FILE")) or os.environ.get("RMUQ_TOKEN")
        self._channel, metadata = _channel(self.server, token, tls_ca or os.environ.get("RMUQ_TLS_CA"))
        if owner:
            metadata.append(("x-rmuq-owner", owner))
        self._metadata = tuple(metadata)
        self._stub = studies_pb2_grpc.StudiesStub(self._channel)

    def close(self):
        self._channel.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _call(self, method, request, timeout=None):
        try:
            return method(request, timeout=timeout or self.timeout, metadata=self._metadata)
        except grpc.RpcError as e:
            raise _error(e) from None

    def create(self, study, priority=0, request_id=""):
        """Queues a study (a dict shaped like the TOML file); returns its record."""
        request = studies_pb2.CreateStudyRequest(
            study=to_message(study, study_pb2), priority=priority, request_id=request_id
        )
        return self._call(self._stub.CreateStudy, request)

    def get(self, study_id):
        return self._call(self._stub.GetStudy, studies_pb2.GetStudyRequest(name=_name(study_id)))

    def list(self, state=None, owner=""):
        """Every study (all pages), newest first; ``state`` is e.g. ``"SUCCEEDED"``."""
        state = studies_pb2.State.Value(state) if state else studies_pb2.STATE_UNSPECIFIED
        studies, token = [], ""
        while True:
            request = studies_pb2.ListStudiesRequest(page_token=token, state=state, owner=owner)
            page = self._call(self._stub.ListStudies, request)
            studies.extend(page.studies)
            if not page.next_page_token:
                return studies
            token = page.next_page_token

    def cancel(self, study_id):
        return self._call(self._stub.CancelStudy, studies_pb2.CancelStudyRequest(name=_name(study_id)))

    def delete(self, study_id):
        self._call(self._stub.DeleteStudy, studies_pb2.DeleteStudyRequest(name=_name(study_id)))

    def watch(self, study_id, from_step=0, timeout=None, retries=8):
        """Yields WatchStudyResponse events until the summary (or raises StudyError on
        the study's error). A dropped connection is reopened from the next step."""
        deadline = None if timeout is None else time.monotonic() + timeout
        next_step, failures, snapshot_seen = from_step, 0, False
        while True:
            remaining = None if deadline is None else max(deadline - time.monotonic(), 0.001)
            request = studies_pb2.WatchStudyRequest(name=_name(study_id), from_step=next_step)
            try:
                for event in self._stub.WatchStudy(request, timeout=remaining, metadata=self._metadata):
                    failures = 0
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
                        raise StudyError(grpc.StatusCode(_code(event.error.code)).name, event.error.message)
                    yield event
                    if kind == "summary":
                        return
                failure = StudyError("UNAVAILABLE", "the stream ended early")
            except grpc.RpcError as e:
                if not _retryable(e):
                    raise _error(e) from None
                failure = _error(e)
            failures += 1
            if failures > retries:
                raise failure
            time.sleep(min(0.1 * 2**failures, 3.0))

    def run(self, study, timeout=None):
        """Creates the study, waits for it and returns its Result."""
        started = time.monotonic()
        record = self.create(study)
        remaining = None if timeout is None else max(timeout - (time.monotonic() - started), 0.001)
        result = Result(record.name.removeprefix("studies/"), record.metrics)
        for event in self.watch(record.name, timeout=remaining):
            kind = event.WhichOneof("event")
            if kind == "snapshot":
                result.metrics = tuple(event.snapshot.metrics)
            elif kind == "window":
                result._add(event.window)
            elif kind == "summary":
                result.summary = _summary_dict(event.summary)
        return result


def _code(value):
    for code in grpc.StatusCode:
        if code.value[0] == value:
            return code.value
    return grpc.StatusCode.UNKNOWN.value


def run(study, server=DEFAULT_SERVER, timeout=None, owner=None, token=None):
    """Runs ``study`` (a dict shaped like the TOML study file) on ``server`` (see
    ``Client``) and returns its Result. ``timeout`` bounds the whole run, in seconds."""
    with Client(server, owner=owner, timeout=timeout or 30.0, token=token) as client:
        return client.run(study, timeout=timeout)
