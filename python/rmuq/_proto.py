"""The rmuq.v1 messages and the Studies service stub, from the descriptor set shipped in the extension.

The extension carries the API's ``FileDescriptorSet``, compiled from proto/
at build time by the same pure-Rust compiler that builds the server, so the
client can never disagree with the server it was built with, and nothing is
generated at import: the message classes come from the descriptors through
``google.protobuf``'s descriptor pool, as protoc's own ``_pb2`` modules make
theirs. The stub is a few lines over ``channel.unary_unary`` and
``channel.unary_stream`` with the methods' paths.
"""

from __future__ import annotations

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

from . import _native

_FILES = descriptor_pb2.FileDescriptorSet.FromString(_native.DESCRIPTOR_SET)
POOL = descriptor_pool.DescriptorPool()


def _add_in_dependency_order(files) -> None:
    added: set[str] = set()
    pending = list(files)
    while pending:
        ready = [f for f in pending if set(f.dependency) <= added]
        if not ready:
            raise RuntimeError(f"the descriptor set lacks imports of {[f.name for f in pending]}")
        for f in ready:
            POOL.AddSerializedFile(f.SerializeToString())
            added.add(f.name)
        pending = [f for f in pending if f.name not in added]


_add_in_dependency_order(_FILES.file)
_CLASSES = message_factory.GetMessageClassesForFiles([f.name for f in _FILES.file], POOL)


def message(full_name: str):
    """The message class of ``full_name`` (``"rmuq.v1.StudyRecord"``)."""
    return _CLASSES[full_name]


def enum_value(enum: str, name: str) -> int:
    """The number of ``name`` in the enum ``enum`` (``"rmuq.v1.State"``)."""
    return POOL.FindEnumTypeByName(enum).values_by_name[name].number


def enum_name(enum: str, number: int) -> str:
    """The name of ``number`` in the enum ``enum``."""
    return POOL.FindEnumTypeByName(enum).values_by_number[number].name


SERVICE = "rmuq.v1.Studies"


class StudiesStub:
    """Callables for every method of ``rmuq.v1.Studies`` on ``channel``."""

    def __init__(self, channel) -> None:
        service = POOL.FindServiceByName(SERVICE)
        for method in service.methods:
            request = message(method.input_type.full_name)
            response = message(method.output_type.full_name)
            path = f"/{SERVICE}/{method.name}"
            make = channel.unary_stream if method.server_streaming else channel.unary_unary
            call = make(path, request_serializer=request.SerializeToString, response_deserializer=response.FromString)
            setattr(self, method.name, call)
