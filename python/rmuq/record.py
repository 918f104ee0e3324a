"""A study as a server holds it, in Python's terms: what ``Client.create``, ``get``, ``list`` and ``cancel`` return.

The ``rmuq.v1.StudyRecord`` message says a study's state with a number and
its times as protobuf timestamps; a person at a prompt wants ``"running"``
and a ``datetime``. :class:`StudyInfo` reads the message once into those,
with the state names of the command line (``rmuq list``: ``queued``,
``running``, ``succeeded``, ``failed``, ``cancelled``), and keeps the message
itself as ``.record`` for anything else it carries.
"""

from __future__ import annotations

import datetime
import json
from dataclasses import dataclass, field
from typing import Any, Optional

from . import _native
from ._proto import POOL

STATES: tuple[str, ...] = ("queued", "running", "succeeded", "failed", "cancelled")
"""The states of a study, as ``StudyInfo.state`` and ``Client.list(state=...)`` name them."""

_PREFIX = "studies/"


def state_name(number: int) -> str:
    """The name of an ``rmuq.v1.State`` number (``"unspecified"`` for one this package does not know)."""
    value = POOL.FindEnumTypeByName("rmuq.v1.State").values_by_number.get(number)
    name = value.name.lower() if value is not None else "unspecified"
    return name if name in STATES else "unspecified"


def state_number(name: str) -> int:
    """The ``rmuq.v1.State`` number of a state name (any case); ValueError naming the allowed ones."""
    wanted = name.lower()
    if wanted not in STATES:
        raise ValueError(f"state: {name!r} is not a state; one of: {', '.join(STATES)}")
    return POOL.FindEnumTypeByName("rmuq.v1.State").values_by_name[wanted.upper()].number


def _time(timestamp, present: bool) -> Optional[datetime.datetime]:
    if not present:
        return None
    return datetime.datetime.fromtimestamp(timestamp.seconds + timestamp.nanos / 1e9, tz=datetime.timezone.utc)


def duration(seconds: float) -> str:
    """``seconds`` for people, as the command line writes them: ``0.42 s``, ``12 s``, ``3 min 20 s``, ``2 h 05 min``."""
    if seconds < 10:
        return f"{seconds:.2f} s"
    if seconds < 60:
        return f"{seconds:.0f} s"
    if seconds < 3600:
        return f"{int(seconds // 60)} min {int(seconds % 60):02d} s"
    return f"{int(seconds // 3600)} h {int(seconds % 3600 // 60):02d} min"


@dataclass(repr=False)
class StudyInfo:
    """One study on a server.

    ``id`` (``"7"``) and ``name`` (``"studies/7"``); ``state`` one of
    :data:`STATES`; ``study_name`` the study's own label; ``steps_done`` of
    ``total_steps``; ``sample_steps`` its work (samples × reported steps,
    what the server's per-owner limit counts); ``estimated_seconds`` the
    time its run is expected to take at the server's measured rate (told
    only by the call that queued it, once the server has measured a run;
    else None); ``metrics`` the names of the metrics it reports; times as
    UTC ``datetime`` (None until they happen); ``error`` why it failed or
    was cancelled; ``record`` the ``rmuq.v1.StudyRecord`` message.
    """

    id: str
    name: str
    owner: str
    state: str
    study_name: str
    priority: int
    steps_done: int
    total_steps: int
    sample_steps: int
    estimated_seconds: Optional[float]
    attempts: int
    metrics: tuple[str, ...]
    create_time: Optional[datetime.datetime]
    start_time: Optional[datetime.datetime]
    end_time: Optional[datetime.datetime]
    error: Optional[str]
    record: Any = field(compare=False)

    @classmethod
    def of(cls, record) -> "StudyInfo":
        """The StudyInfo of an ``rmuq.v1.StudyRecord`` message."""
        return cls(
            id=record.name.removeprefix(_PREFIX),
            name=record.name,
            owner=record.owner,
            state=state_name(record.state),
            study_name=record.study.name,
            priority=record.priority,
            steps_done=record.steps_done,
            total_steps=record.total_steps,
            sample_steps=record.sample_steps,
            estimated_seconds=record.estimated_seconds if record.HasField("estimated_seconds") else None,
            attempts=record.attempts,
            metrics=tuple(record.metrics),
            create_time=_time(record.create_time, record.HasField("create_time")),
            start_time=_time(record.start_time, record.HasField("start_time")),
            end_time=_time(record.end_time, record.HasField("end_time")),
            error=record.error.message if record.HasField("error") else None,
            record=record,
        )

    @property
    def study(self):
        """The study as submitted (its ``rmuq.v1.Study`` message)."""
        return self.record.study

    @property
    def summary(self) -> Optional[dict[str, Any]]:
        """The summary of a succeeded study as ``summary.json`` holds it (a dict); else None."""
        if not self.record.HasField("summary"):
            return None
        return json.loads(_native.summary_from_proto(self.record.summary.SerializeToString()))

    def work(self) -> str:
        """Its work in words: ``"123 sample-steps, about 2.50 s at the server's measured rate"``."""
        if self.estimated_seconds is None:
            time = "no run time estimate yet (the server has measured no run)"
        else:
            time = f"about {duration(self.estimated_seconds)} at the server's measured rate"
        return f"{self.sample_steps} sample-steps, {time}"

    def __repr__(self) -> str:
        label = f" {self.study_name!r}" if self.study_name else ""
        return (
            f"<StudyInfo {self.name}{label}: {self.state}, owner {self.owner}, "
            f"step {self.steps_done}/{self.total_steps}, {self.sample_steps} sample-steps>"
        )

    __str__ = __repr__
