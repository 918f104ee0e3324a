"""Regenerates the gRPC stubs from proto/: ``python -m rmuq.generate``.

Importing rmuq does this by itself when the stubs are missing or older than
the .proto files; this entry point forces it (after editing a .proto file
in place, say) and prints where they went.
"""

from . import _stubs

if __name__ == "__main__":
    print(_stubs.generate(force=True))
