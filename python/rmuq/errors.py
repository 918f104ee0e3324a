"""The exceptions of rmuq, the same for in-process and server runs.

A study that cannot run is refused before any work starts, with every
refused field named by its dotted path in the study file (``task.dt``,
``designs[3].task.kp``), so that a loop can report or repair it; anything
else that stops a run (a server's refusal or failure, a cancelled study) is
a :class:`StudyError` with the gRPC code's name.
"""

from __future__ import annotations


class StudyError(Exception):
    """A study that was refused, failed or was cancelled.

    ``code`` is the gRPC status code's name (``"INVALID_ARGUMENT"``,
    ``"UNAVAILABLE"``, ...; ``"CANCELLED"`` for an in-process run that was
    stopped) and ``message`` the explanation.
    """

    def __init__(self, code: str, message: str) -> None:
        super().__init__(f"{code}: {message}")
        self.code = code
        self.message = message


class InvalidStudy(StudyError, ValueError):
    """A study (or a design of a batch) that breaks a rule, refused before any work.

    ``fields`` lists ``(field, message)`` pairs: the dotted path of each
    refused field and what is allowed there.
    """

    def __init__(self, fields: list[tuple[str, str]]) -> None:
        self.fields = [(str(f), str(m)) for f, m in fields]
        super().__init__("INVALID_ARGUMENT", "; ".join(f"{f}: {m}" for f, m in self.fields) or "invalid study")
