"""A finished study's numbers as numpy arrays: one type for in-process and server runs.

Both kinds of run end in the same flat buffers, laid out by the native
extension from the core's windows (an in-process run's directly, a server's
after decoding its ``rmuq.v1.Window`` messages), so a result does not depend
on where the study ran: the same study and seed give the same bits.

``result.series["random_matrix"].stats["e_x"]["mean"]`` is the mean position
error at every step (NaN where no sample was running); ``result.t`` the
times; ``result.schedule`` the dispersions the random-matrix series used;
``result.summary`` the end-of-study summary, as ``summary.json`` holds it.

A series that lost samples has statistics over the samples still running at
each step, but no integral: :meth:`Result.integral` is None for it, as the
summary's integrals are, since an integral over the samples that remain
would reward a design for losing the ones that went wrong.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any, Optional

import numpy as np

from . import _native

STATISTICS: tuple[str, ...] = tuple(_native.STATISTICS)
"""The statistics of each metric over the samples at one step."""


def _f64(buffer: bytes) -> np.ndarray:
    return np.frombuffer(buffer, dtype=np.float64)


def _u64(buffer: bytes) -> np.ndarray:
    return np.frombuffer(buffer, dtype=np.uint64)


def integral(t: np.ndarray, y: np.ndarray) -> float:
    """Trapezoidal integral of ``y`` over ``t``, summed in step order as the core
    sums its summary figures."""
    total = 0.0
    for k in range(1, len(t)):
        total += 0.5 * (t[k] - t[k - 1]) * (y[k - 1] + y[k])
    return total


@dataclass
class SeriesResult:
    """Per-step statistics of one series (``nominal``, ``parametric`` or ``random_matrix``).

    ``stats[metric][statistic]`` is an array over steps (NaN where no sample
    ran); ``n`` samples running, ``lost`` samples lost so far and
    ``redraws`` parameter redraws, per step; ``cond_mean`` and ``cond_max``
    the condition number of the nominal input matrix over the samples;
    ``first_lost_step`` the step at which the first sample was lost (None:
    none was).
    """

    name: str
    n: np.ndarray
    lost: np.ndarray
    redraws: np.ndarray
    stats: dict[str, dict[str, np.ndarray]]
    cond_mean: np.ndarray
    cond_max: np.ndarray
    first_lost_step: Optional[int] = None
    precision: Optional[dict[str, Any]] = None
    """A study run until precise: what the series' last check found, as
    summary.json's ``precision`` (``samples`` used, ``reached``,
    ``budget_stopped``, the worst ``half_width`` against its ``target``, ...)."""

    def mean(self, metric: str = "e_x") -> np.ndarray:
        """The mean of ``metric`` at every step."""
        return self.stats[metric]["mean"]

    def std(self, metric: str = "e_x") -> np.ndarray:
        """The sample standard deviation (n - 1) of ``metric`` at every step."""
        return self.stats[metric]["std"]


@dataclass
class Schedule:
    """The dispersions the random-matrix series used at every step.

    ``sigma_m``, ``sigma_c``, ``sigma_e`` are arrays over steps; ``clamped``
    counts, per step, how many of the three were clamped to ``sigma_max``.
    """

    sigma_m: np.ndarray
    sigma_c: np.ndarray
    sigma_e: np.ndarray
    clamped: np.ndarray


@dataclass
class Result:
    """A finished study.

    ``step`` and ``t`` (s) per step; ``series`` by name; ``schedule`` when
    the random-matrix series ran (else None); ``summary`` the end-of-study
    summary as ``summary.json`` holds it (a dict); ``id`` the server's study
    id, None for an in-process run; ``metrics`` the names of the reported
    metrics (the study's mechanism's), in the engine's order.
    """

    step: np.ndarray
    t: np.ndarray
    series: dict[str, SeriesResult]
    schedule: Optional[Schedule]
    summary: dict[str, Any]
    id: Optional[str] = None
    metrics: tuple[str, ...] = field(default=())

    def integral(self, series: str, metric: str = "e_x", statistic: str = "mean") -> Optional[float]:
        """Trapezoidal integral over t of one statistic; None where the series lost a
        sample (see the module's doc)."""
        if self.series[series].first_lost_step is not None:
            return None
        return integral(self.t, self.series[series].stats[metric][statistic])

    def to_pandas(self):
        """The statistics as a long pandas DataFrame, one row per (series, step, metric),
        with the columns of stats.csv. Needs pandas (``pip install 'rmuq[pandas]'``)."""
        try:
            import pandas as pd
        except ImportError as e:
            raise ImportError("Result.to_pandas needs pandas: pip install 'rmuq[pandas]'") from e
        frames = []
        steps = len(self.t)
        for name, s in self.series.items():
            for metric in self.metrics:
                columns = {
                    "series": name,
                    "step": self.step,
                    "t": self.t,
                    "metric": metric,
                    "n": s.n,
                    "lost": s.lost,
                }
                columns.update({stat: s.stats[metric][stat] for stat in STATISTICS})
                frames.append(pd.DataFrame(columns, index=range(steps)))
        return pd.concat(frames, ignore_index=True)


def from_columns(columns: dict[str, Any], summary_json: str, study_id: Optional[str] = None) -> Result:
    """A Result from the native extension's buffers and a summary's JSON text.

    The metric names come with the buffers (the study's mechanism's, from
    the plan in process or the study record from a server), in the order of
    the statistics.
    """
    metrics = tuple(columns["metrics"])
    steps = len(columns["t"]) // 8
    series = {}
    step = _u64(columns["step"])
    for name, c in columns["series"].items():
        table = _f64(c["stats"]).reshape(steps, len(metrics), len(STATISTICS))
        stats = {m: {s: table[:, i, j] for j, s in enumerate(STATISTICS)} for i, m in enumerate(metrics)}
        lost = _u64(c["lost"])
        losing = np.flatnonzero(lost > 0)
        series[name] = SeriesResult(
            name=name,
            n=_u64(c["n"]),
            lost=lost,
            first_lost_step=int(step[losing[0]]) if len(losing) else None,
            redraws=_u64(c["redraws"]),
            stats=stats,
            cond_mean=_f64(c["cond_mean"]),
            cond_max=_f64(c["cond_max"]),
        )
    summary = json.loads(summary_json)
    for s in summary.get("series", []):
        if s.get("series") in series:
            series[s["series"]].precision = s.get("precision")
    sigma = columns["sigma"]
    schedule = None
    if sigma is not None:
        schedule = Schedule(
            sigma_m=_f64(sigma["sigma_m"]),
            sigma_c=_f64(sigma["sigma_c"]),
            sigma_e=_f64(sigma["sigma_e"]),
            clamped=_u64(sigma["clamped"]),
        )
    return Result(
        step=step,
        t=_f64(columns["t"]),
        series=series,
        schedule=schedule,
        summary=summary,
        id=study_id,
        metrics=metrics,
    )
