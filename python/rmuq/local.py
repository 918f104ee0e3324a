"""Studies and batches of designs run in this process, on the core engine.

No server is needed for one person's loop: :func:`run` and :func:`evaluate`
call the engine through the native extension, which releases the GIL while
it runs (other Python threads go on) and stops at the next window when
Ctrl-C arrives, raising ``KeyboardInterrupt``. The numbers are those of
``rmuq run --local`` and of a server, bit for bit, on any number of threads.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import Any, Optional

from . import _native
from .result import OVER, Result, SeriesFigures, figures_of, from_columns
from .study import StudyLike, to_json, value_json

LOST_CAUSE = (
    "a sample is lost when it diverges (its state or a metric is not finite, a rate passes task.max_rate, "
    "a URDF joint passes its limit far) or its step cannot be solved (loops that do not close, a singular "
    'matrix); at the edge of the explicit step\'s stability, task.integrator = "linear_implicit_euler" or '
    "smaller gains hold it"
)
"""Why a sample is lost (docs/model.md, "Lost samples"): a summary keeps how
many and from which step, and these are the only ways it happens. The
command line says the same (``client/src/losses.rs``, ``CAUSE``)."""


def run(study: StudyLike, threads: Optional[int] = None) -> Result:
    """Runs ``study`` (a dict shaped like the TOML study file, or a file's path)
    on ``threads`` worker threads (None: one per core) and returns its Result.

    Raises :class:`rmuq.InvalidStudy` (with ``.fields``) before any work when
    the study breaks a rule, and :class:`rmuq.EngineError` with its cause as
    soon as the engine fails (a panic on any of its threads).
    """
    columns, summary = _native.run(to_json(study), _threads(threads))
    return from_columns(columns, summary)


def validate(study: StudyLike) -> str:
    """Checks ``study`` without running it; returns it as TOML with every default
    filled in, or raises :class:`rmuq.InvalidStudy`."""
    return _native.validate(to_json(study))


@dataclass(repr=False)
class Evaluation:
    """One design's outcome: ``design`` as given, ``series`` its figures by
    series name (:class:`rmuq.SeriesFigures`), ``summary`` its summary.json
    dict, and ``result`` its full statistics (only when the batch was run
    with ``full=True``).

    ``error`` is None, or why the design's run failed (the engine's message,
    ``"the engine failed: ..."``); a failed design has no figures
    (``series`` is empty, ``summary`` and ``result`` are None) and the other
    designs of its batch are complete. ``print(evaluation)`` shows a few
    lines: the design, and each series' samples, lost samples and finals.
    """

    design: dict[str, Any]
    series: dict[str, SeriesFigures]
    summary: Optional[dict[str, Any]]
    result: Optional[Result]
    error: Optional[str] = None
    influence: dict[str, tuple[bytes, bytes]] = field(default_factory=dict, repr=False)
    """A design run until precise in-process: each series' samples' shares in
    its objective, which :meth:`difference` reads."""

    def objective(
        self,
        weight: float = 0.0,
        series: str = "random_matrix",
        metric: str = "e_x",
        statistic: str = "mean",
        over: str = "integral",
    ) -> float:
        """``integral of statistic(metric) + weight * integral of std(metric)`` of
        ``series`` (``over="final"``: both at the last step instead); by default
        ``integral of mean e_x + weight * integral of std e_x``, the core's
        ``rmuq::design::Objective``. Infinite for a design whose run failed, or
        whose series lost a sample (docs/model.md, "Lost samples"), so that a
        minimiser never prefers it. A series the design does not run is a
        KeyError; a metric its study does not report, a statistic or an
        ``over`` that does not exist, a ValueError naming the argument and
        what is allowed."""
        if over not in OVER:
            raise ValueError(f"over: {over!r} is not one of: {', '.join(OVER)}")
        if self.error is not None:
            return math.inf
        figures = self.series[series]
        take = figures.integral if over == "integral" else figures.final
        value, std = take(metric, statistic), take(metric, "std")
        if figures.lost > 0 or value is None or std is None:
            return math.inf
        return value + weight * std

    def why_inf(self, series: str = "random_matrix") -> Optional[str]:
        """Why :meth:`objective` of ``series`` is ``inf``: the design's failure, or
        how many samples the series lost from which step and why
        (:data:`LOST_CAUSE`); None where it is finite."""
        if self.error is not None:
            return f"the design failed: {self.error}"
        figures = self.series[series]
        if figures.lost == 0:
            return None
        return (
            f"{series}: objective inf: {_lost(figures.lost, self._samples(series), figures.first_lost_step)}: "
            f"{LOST_CAUSE}; an objective over the samples left would reward losing them"
        )

    def _samples(self, series: str) -> Optional[int]:
        found = (s.get("samples") for s in (self.summary or {}).get("series", []) if s["series"] == series)
        return next(found, None)

    def __repr__(self) -> str:
        lines = [f"<Evaluation of {self.design!r}" + (f": failed: {self.error}" if self.error else "")]
        for name, figures in self.series.items():
            lost = "0 lost" if figures.lost == 0 else f"{figures.lost} lost (first at step {figures.first_lost_step})"
            samples = self._samples(name)
            counted = f"{samples} sample{'' if samples == 1 else 's'}, " if samples is not None else ""
            lines.append(f"  {name}: {counted}{lost}, {figures.finals()}")
            if figures.lost > 0:
                lines.append(f"    objective inf: {LOST_CAUSE}")
        return "\n".join(lines) + ">"

    __str__ = __repr__

    def difference(
        self, other: "Evaluation", weight: float = 0.0, series: str = "random_matrix", confidence: float = 0.95
    ) -> Optional[Difference]:
        """``self.objective(weight, series) - other.objective(weight, series)`` with its
        confidence interval (docs/model.md, "The difference of two designs").

        Both designs ran with common random numbers, each until its own
        precision target: the samples they share make their difference more
        precise than either objective. None unless both ran until precise
        (``rmuq.evaluate`` or ``Client.evaluate`` with a ``precision``
        table) and the series lost no sample in either."""
        a, b = self.influence.get(series), other.influence.get(series)
        oa, ob = self.objective(weight, series), other.objective(weight, series)
        if a is None or b is None or math.isinf(oa) or math.isinf(ob):
            return None
        found = _native.difference(a, oa, b, ob, float(weight), float(confidence))
        if found is None:
            return None
        estimate, half_width, common = found
        return Difference(estimate=estimate, half_width=half_width, confidence=confidence, common_samples=common)


@dataclass
class Difference:
    """The difference of two designs' objectives, ``estimate`` ± ``half_width`` at
    ``confidence``, from the ``common_samples`` samples the two designs share."""

    estimate: float
    half_width: float
    confidence: float
    common_samples: int


def evaluate(
    study: StudyLike,
    designs: Sequence[Mapping[str, Any]],
    threads: Optional[int] = None,
    full: bool = False,
) -> list[Evaluation]:
    """Runs one batch: each design (a dict of dotted field names to values, e.g.
    ``{"task.kp": [20, 20, 20, 20], "task.kd": 4}``) overrides fields of the
    base ``study``; every design runs on the study's seed and the same random
    streams (common random numbers), so differences between designs carry no
    Monte Carlo noise. The designs run side by side on ``threads`` workers.

    Returns one :class:`Evaluation` per design, in order; design ``k`` equals
    :func:`run` of its overridden study bit for bit. ``full=True`` also keeps
    each design's per-step statistics. A bad override is refused before any
    work with :class:`rmuq.InvalidStudy` naming ``designs[k].field``. A
    design whose run fails carries the engine's error (``Evaluation.error``,
    objective ``inf``) and the others run to their end.
    """
    designs, encoded = encode_designs(designs)
    answers = _native.evaluate(to_json(study), encoded, _threads(threads), full)
    out = []
    for design, (summary, columns, error, influence) in zip(designs, answers):
        if error is not None:
            out.append(failed(design, error))
        else:
            done = evaluation(design, summary, None if columns is None else from_columns(columns, summary))
            done.influence = dict(influence)
            out.append(done)
    return out


def encode_designs(designs: Sequence[Mapping[str, Any]]) -> tuple[list[dict[str, Any]], list[list[tuple[str, str]]]]:
    """The designs as given (dicts) and as ``(field, JSON text)`` pairs, the
    form the core's override rule reads in-process and on a server."""
    designs = [dict(d) for d in designs]
    for k, d in enumerate(designs):
        for name in d:
            if not isinstance(name, str):
                raise TypeError(f"designs[{k}]: field names are dotted strings such as 'task.kp', not {name!r}")
    return designs, [[(name, value_json(value)) for name, value in d.items()] for d in designs]


def evaluation(
    design: dict[str, Any],
    summary_text: str,
    result: Optional[Result],
    influence: Optional[dict[str, tuple[bytes, bytes]]] = None,
) -> Evaluation:
    """One design's Evaluation from its summary (JSON text, as summary.json)
    and, for a design run until precise, its samples' influence."""
    summary = json.loads(summary_text)
    return Evaluation(
        design=design, series=figures_of(summary), summary=summary, result=result, influence=dict(influence or {})
    )


def failed(design: dict[str, Any], error: str) -> Evaluation:
    """The Evaluation of a design whose run failed with ``error``."""
    return Evaluation(design=design, series={}, summary=None, result=None, error=error)


def _lost(lost: int, samples: Optional[int], first: Optional[int]) -> str:
    """``3 of 20 lost from step 17``, as the command line writes it."""
    of = "" if samples is None else f" of {samples}"
    return f"{lost}{of} lost from step {first}"


def _threads(threads: Optional[int]) -> Optional[int]:
    if threads is None:
        return None
    if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
        raise ValueError(f"threads: expected a whole number >= 1 (or None for one per core), got {threads!r}")
    return threads
