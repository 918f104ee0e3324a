"""The exceptions of rmuq, the same for in-process and server runs.

A study that cannot run is refused before any work starts, with every
refused field named by its dotted path in the study file (``task.dt``,
``designs[3].task.kp``), so that a loop can report or repair it. A failure
of the engine itself, in this process or on a server, is an
:class:`EngineError` with its cause, raised as soon as it happens rather than
left to hang or crash the interpreter. Anything else that stops a run (a
server's refusal, a cancelled study) is a :class:`StudyError` with the gRPC
code's name.

A server's refusal reads ``CODE: message``, as gRPC names it. The two
errors that the core itself raises, in this process as on a server, read as
the core writes them instead: ``invalid study: task.dt: must be > 0 s (got
-1)`` and ``the engine failed: ...``; their ``code`` is kept for a program
that tells errors apart.
"""

from __future__ import annotations

from typing import Optional


class StudyError(Exception):
    """A study that was refused, failed or was cancelled.

    ``code`` is the gRPC status code's name (``"INVALID_ARGUMENT"``,
    ``"UNAVAILABLE"``, ...; ``"CANCELLED"`` for an in-process run that was
    stopped) and ``message`` the explanation.
    """

    def __init__(self, code: str, message: str, text: Optional[str] = None) -> None:
        # ``text``: how the error reads, when not as a server's status.
        super().__init__(f"{code}: {message}" if text is None else text)
        self.code = code
        self.message = message


class InvalidStudy(StudyError, ValueError):
    """A study (or a design of a batch) that breaks a rule, refused before any work.

    ``fields`` lists ``(field, message)`` pairs: the dotted path of each
    refused field and what is allowed there.
    """

    def __init__(self, fields: list[tuple[str, str]]) -> None:
        self.fields = [(str(f), str(m)) for f, m in fields]
        message = "; ".join(f"{f}: {m}" for f, m in self.fields)
        # The core's words (rmuq::InvalidStudy), as `rmuq run` prints them.
        text = f"invalid study: {message}" if message else "invalid study"
        super().__init__("INVALID_ARGUMENT", message or "invalid study", text)


class EngineError(StudyError, RuntimeError):
    """The engine failed while it ran a study: a bug, reported with its cause.

    ``message`` is the engine's, e.g. ``"the engine failed: index out of
    bounds"``; ``code`` is ``"INTERNAL"``, as a server reports the failure.
    Raised by :func:`rmuq.run` and by a server run whose study failed so;
    :func:`rmuq.evaluate` reports it per design instead (``Evaluation.error``).
    """

    def __init__(self, message: str) -> None:
        super().__init__("INTERNAL", message, message)
