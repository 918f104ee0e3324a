"""Generated gRPC stubs for rmuq.v1, built from the repository's proto/ files.

The stubs are generated on first use with grpcio-tools' bundled protoc (no
system protoc), into ``_generated/`` next to this file, and regenerated when
a .proto file is newer than them. The generated ``rmuq/v1`` modules become
subpackages of this package (``rmuq.v1.studies_pb2``), which is the import
path the generated code itself uses.
"""

import os
import pathlib
import shutil
import sys

_HERE = pathlib.Path(__file__).resolve().parent
_OUT = _HERE / "_generated"
_PROTOS = ["rmuq/v1/study.proto", "rmuq/v1/stats.proto", "rmuq/v1/studies.proto", "google/rpc/status.proto"]


def proto_dir():
    """The proto/ directory: $RMUQ_PROTO_DIR, else the repository's (python/../proto)."""
    given = os.environ.get("RMUQ_PROTO_DIR")
    root = pathlib.Path(given) if given else _HERE.parent.parent / "proto"
    if not (root / _PROTOS[0]).is_file():
        raise RuntimeError(f"cannot find the rmuq protos in {root}; set RMUQ_PROTO_DIR to the proto/ directory")
    return root


def _stale(root):
    newest_proto = max((root / p).stat().st_mtime for p in _PROTOS)
    outputs = [_OUT / "rmuq/v1/studies_pb2.py", _OUT / "rmuq/v1/studies_pb2_grpc.py"]
    return not all(o.exists() and o.stat().st_mtime >= newest_proto for o in outputs)


def generate(force=False):
    """Generates the stubs into _generated/ (only when missing or stale, unless forced).

    They are written to a private directory first and renamed into place, so
    that no process imports half-written stubs; and processes starting at the
    same time take turns (a lock file), so that a second one finds the first
    one's stubs fresh instead of swapping the directory under its imports.
    """
    root = proto_dir()
    if not force and not _stale(root):
        return _OUT
    with _exclusive(_HERE / ".generate.lock"):
        if not force and not _stale(root):
            return _OUT
        return _write(root)


class _exclusive:
    """An exclusive lock on `path` where the platform has fcntl (else no lock)."""

    def __init__(self, path):
        self.path = path
        self.file = None

    def __enter__(self):
        try:
            import fcntl
        except ImportError:
            return self
        self.file = open(self.path, "a")
        fcntl.flock(self.file, fcntl.LOCK_EX)
        return self

    def __exit__(self, *exc):
        if self.file is not None:
            self.file.close()
        return False


def _write(root):
    import grpc_tools
    from grpc_tools import protoc

    well_known = pathlib.Path(grpc_tools.__file__).resolve().parent / "_proto"
    fresh = _HERE / f"_generated.tmp-{os.getpid()}"
    shutil.rmtree(fresh, ignore_errors=True)
    fresh.mkdir()
    args = [
        "grpc_tools.protoc",
        f"-I{root}",
        f"-I{well_known}",
        f"--python_out={fresh}",
        f"--grpc_python_out={fresh}",
        *_PROTOS,
    ]
    if protoc.main(args) != 0:
        shutil.rmtree(fresh, ignore_errors=True)
        raise RuntimeError(f"generating the rmuq stubs from {root} failed")
    if _OUT.exists():
        old = _HERE / f"_generated.old-{os.getpid()}"
        try:
            os.rename(_OUT, old)
        except OSError:
            pass
        shutil.rmtree(old, ignore_errors=True)
    try:
        os.rename(fresh, _OUT)
    except OSError:
        # Another process put the same fresh stubs in place first.
        shutil.rmtree(fresh, ignore_errors=True)
    return _OUT


def load():
    """Generates if needed and makes ``rmuq.v1`` and ``google.rpc`` importable."""
    out = generate()
    package = sys.modules["rmuq"]
    if str(out / "rmuq") not in package.__path__:
        package.__path__.append(str(out / "rmuq"))
    # Appended, so an installed googleapis-common-protos (the same status.proto) wins.
    if str(out) not in sys.path:
        sys.path.append(str(out))
    from rmuq.v1 import stats_pb2, studies_pb2, studies_pb2_grpc, study_pb2  # noqa: F401

    return study_pb2, stats_pb2, studies_pb2, studies_pb2_grpc
