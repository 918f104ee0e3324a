"""A Python gRPC client against rmuq-server: stubs generated from proto/ by
grpcio-tools (no system protoc), a small study created, watched to its end,
and the health service checked.

The server is reached over its Unix socket, as a local user would, with
the HTTP/2 authority set (grpcio would otherwise send the socket's path as
the authority); the owner is then this process's operating-system user.

Usage: watch_study.py PROTO_DIR unix:///PATH
Prints one JSON line with what it saw, for the Rust test to check.
"""

import json
import os
import sys
import tempfile

import grpc
import grpc_tools
from grpc_health.v1 import health_pb2, health_pb2_grpc
from grpc_tools import protoc

PROTOS = [
    "rmuq/v1/study.proto",
    "rmuq/v1/stats.proto",
    "rmuq/v1/evaluation.proto",
    "rmuq/v1/studies.proto",
    "google/rpc/status.proto",
]


def generate(proto_dir, out):
    well_known = os.path.join(os.path.dirname(grpc_tools.__file__), "_proto")
    args = ["grpc_tools.protoc", f"-I{proto_dir}", f"-I{well_known}", f"--python_out={out}", f"--grpc_python_out={out}"]
    if protoc.main(args + PROTOS) != 0:
        sys.exit("protoc failed")
    sys.path.insert(0, out)


def main():
    proto_dir, address = sys.argv[1], sys.argv[2]
    generate(proto_dir, tempfile.mkdtemp(prefix="rmuq-stubs-"))
    from rmuq.v1 import stats_pb2, studies_pb2, studies_pb2_grpc, study_pb2

    channel = grpc.insecure_channel(address, options=[("grpc.default_authority", "localhost")])
    grpc.channel_ready_future(channel).result(timeout=10)

    health = health_pb2_grpc.HealthStub(channel)
    serving = health.Check(health_pb2.HealthCheckRequest(service="rmuq.v1.Studies"), timeout=10)
    assert serving.status == health_pb2.HealthCheckResponse.SERVING, serving

    studies = studies_pb2_grpc.StudiesStub(channel)
    study = study_pb2.Study(
        name="from python",
        samples=8,
        seed=3,
        window_steps=25,
        task=study_pb2.Task(t_end=0.5, kp=study_pb2.Numbers(scalar=20.0)),
        uncertainty=study_pb2.Uncertainty(
            model="random_matrix",
            random_matrix=study_pb2.RandomMatrix(
                sigma_m=study_pb2.Sigma(constant=0.05),
                sigma_c=study_pb2.Sigma(table=study_pb2.SigmaTable(rows=[study_pb2.SigmaPoint(t=0.0, sigma=0.1)])),
                sigma_e=study_pb2.Sigma(calibrated=study_pb2.Calibrated()),
            ),
            calibration=study_pb2.Calibration(samples=4),
        ),
    )
    created = studies.CreateStudy(studies_pb2.CreateStudyRequest(study=study, request_id="py-1"), timeout=10)
    try:
        studies.GetStudy(studies_pb2.GetStudyRequest(name=created.name), metadata=[("x-rmuq-owner", "mallory")], timeout=10)
        sys.exit("a request naming another owner was accepted on the socket")
    except grpc.RpcError as e:
        assert e.code() == grpc.StatusCode.PERMISSION_DENIED, e
    assert created.state == studies_pb2.QUEUED, created

    try:
        studies.CreateStudy(studies_pb2.CreateStudyRequest(study=study_pb2.Study(samples=0)), timeout=10)
        sys.exit("an invalid study was accepted")
    except grpc.RpcError as e:
        assert e.code() == grpc.StatusCode.INVALID_ARGUMENT, e

    steps, states, summary, first = [], [], None, None
    for event in studies.WatchStudy(studies_pb2.WatchStudyRequest(name=created.name), timeout=60):
        kind = event.WhichOneof("event")
        first = first or kind
        if kind == "window":
            for step in event.window.steps:
                steps.append(step.step)
                assert [s.series for s in step.series] == [stats_pb2.SERIES_NOMINAL, stats_pb2.SERIES_RANDOM_MATRIX]
                assert len(step.series[1].stats.metrics) == 12
        elif kind == "state_change":
            states.append(studies_pb2.State.Name(event.state_change.state))
        elif kind == "summary":
            summary = event.summary
        elif kind == "error":
            sys.exit(f"the study failed: {event.error.message}")

    record = studies.GetStudy(studies_pb2.GetStudyRequest(name=created.name), timeout=10)
    print(json.dumps({
        "name": created.name,
        "owner": record.owner,
        "first": first,
        "steps": steps,
        "states": states,
        "state": studies_pb2.State.Name(record.state),
        "final_e_x_mean": summary.series[-1].final_e_x_mean if summary else None,
        "summary_samples": summary.study.samples if summary else None,
    }))


if __name__ == "__main__":
    main()
