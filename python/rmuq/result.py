"""A finished study's numbers as numpy arrays: one type for in-process and server runs.

Both kinds of run end in the same flat buffers, laid out by the native
extension from the core's windows (an in-process run's directly, a server's
after decoding its ``rmuq.v1.Window`` messages), so a result does not depend
on where the study ran: the same study and seed give the same bits.

``result.series["random_matrix"].stats["e_x"]["mean"]`` is the mean position
error at every step (NaN where no sample was running); ``result.t`` the
times; ``result.schedule`` the dispersions the random-matrix series used;
``result.summary`` the end-of-study summary, as ``summary.json`` holds it.

Each series also carries its figures of merit from the summary
(``result.series["nominal"].figures``, a :class:`SeriesFigures`): the final
statistics and their integrals over t of every metric the study's mechanism
reports (``final_e_q_mean`` for a URDF robot, ``final_e_phi_mean`` for the
built-ins, ``figures.integral("track_x", "p95")`` for any).

``print(result)`` shows a few lines (the study, its series, samples, lost
samples and final values), never the arrays.

A series that lost samples has statistics over the samples still running at
each step, but no integral: :meth:`Result.integral` is None for it, as the
summary's integrals are, since an integral over the samples that remain
would reward a design for losing the ones that went wrong.
"""

from __future__ import annotations

import json
import re
from collections.abc import Mapping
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


OVER: tuple[str, ...] = ("integral", "final")
"""How an objective takes a statistic over a run: its integral over t, or its value at the last step."""

# `final_<metric>_<statistic>` and `<metric>_<statistic>_integral`, as summary.json names them.
_FINAL = re.compile(r"final_(?P<metric>.+)_(?P<statistic>mean|std|min|max|p05|p50|p95)")
_INTEGRAL = re.compile(r"(?P<metric>.+)_(?P<statistic>mean|std|min|max|p05|p50|p95)_integral")


@dataclass(repr=False)
class SeriesFigures:
    """One series' figures of merit over a whole run, as its summary holds them.

    Integrals are trapezoidal over t (the metric's unit times s), and None
    where the series lost a sample: an integral over the samples that remain
    would reward a design for losing the ones that went wrong. Finals are at
    the last step (None if every sample was lost); ``first_lost_step`` is the
    step at which the first sample was lost (None: none was).

    Every metric the study reports has its figures in ``metrics`` (by name:
    ``final_mean`` ... ``final_p95``, ``mean_integral`` ... ``p95_integral``),
    read with :meth:`final` and :meth:`integral`, or as attributes named as
    summary.json names them: ``final_e_phi_mean`` for the built-ins,
    ``final_e_q_mean`` for a URDF robot, ``tau_max_p95_integral``. A metric
    the mechanism does not report is an error naming the ones it does.
    """

    series: str
    e_x_mean_integral: Optional[float]
    e_x_std_integral: Optional[float]
    final_e_x_mean: Optional[float]
    final_e_x_std: Optional[float]
    lost: int
    first_lost_step: Optional[int] = None
    metrics: dict[str, dict[str, Optional[float]]] = field(default_factory=dict)
    # The series' summary as given, for a summary stored before the per-metric figures.
    _raw: dict[str, Any] = field(default_factory=dict, compare=False)

    @classmethod
    def of(cls, summary: Mapping[str, Any]) -> "SeriesFigures":
        """The figures of one entry of a summary's ``series`` (summary.json leaves out
        ``first_lost_step`` where no sample was lost, and a metric the mechanism does not report)."""
        return cls(
            series=summary["series"],
            e_x_mean_integral=summary.get("e_x_mean_integral"),
            e_x_std_integral=summary.get("e_x_std_integral"),
            final_e_x_mean=summary.get("final_e_x_mean"),
            final_e_x_std=summary.get("final_e_x_std"),
            lost=summary["lost"],
            first_lost_step=summary.get("first_lost_step"),
            metrics=dict(summary.get("metrics", {})),
            _raw=dict(summary),
        )

    def _figure(self, metric: str, key: str) -> Optional[float]:
        if metric in self.metrics:
            return self.metrics[metric][key]
        if not self.metrics:
            # An older summary: only its own fields are known.
            old = f"final_{metric}_{key[6:]}" if key.startswith("final_") else f"{metric}_{key}"
            if old in self._raw:
                return self._raw[old]
        reported = ", ".join(self.metrics) or ", ".join(_old_metrics(self._raw))
        raise ValueError(f"metric: {metric!r} is not a metric this study reports; one of: {reported}")

    def final(self, metric: str = "e_x", statistic: str = "mean") -> Optional[float]:
        """The ``statistic`` of ``metric`` over the samples at the last step (None if none was running)."""
        return self._figure(metric, f"final_{_statistic(statistic)}")

    def integral(self, metric: str = "e_x", statistic: str = "mean") -> Optional[float]:
        """The trapezoidal integral over t of the ``statistic`` of ``metric`` (None if a sample was lost)."""
        return self._figure(metric, f"{_statistic(statistic)}_integral")

    def __getattr__(self, name: str) -> Any:
        # Only names that no field holds reach here; a dataclass being built
        # (copy, pickle) has no fields yet, and must not recurse into them.
        if name.startswith("_") or "metrics" not in self.__dict__:
            raise AttributeError(name)
        for pattern, read in ((_FINAL, self.final), (_INTEGRAL, self.integral)):
            found = pattern.fullmatch(name)
            if found:
                try:
                    return read(found["metric"], found["statistic"])
                except ValueError as e:
                    raise AttributeError(f"{name}: {e}") from None
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def finals(self) -> str:
        """The final mean ± std of the error metrics the series reports, in words:
        ``final e_x 1.234e-04 ± 5.60e-06, e_phi 2.000e-05 ± 1.00e-06``."""
        return _finals(self)

    def __repr__(self) -> str:
        return f"<SeriesFigures {self.series}: {self.finals()}>"

    __str__ = __repr__


def _statistic(statistic: str) -> str:
    if statistic not in STATISTICS:
        raise ValueError(f"statistic: {statistic!r} is not a statistic; one of: {', '.join(STATISTICS)}")
    return statistic


def _old_metrics(raw: Mapping[str, Any]) -> list[str]:
    """The metrics an older summary's own fields name (``final_e_x_mean`` -> ``e_x``)."""
    return [m["metric"] for k in raw if (m := _FINAL.fullmatch(k)) and m["statistic"] == "mean"]


def figures_of(summary: Mapping[str, Any]) -> dict[str, SeriesFigures]:
    """The figures of merit of each series of a summary (summary.json's dict), by series name."""
    return {s["series"]: SeriesFigures.of(s) for s in summary["series"]}


# The metrics a short print shows the finals of: the mechanism's error metrics.
_HEADLINE = ("e_x", "e_phi", "e_q")


def _finals(figures: SeriesFigures) -> str:
    """``final e_x 1.2e-04 ± 3.4e-06, e_phi ...`` of the error metrics the series reports."""
    shown = [m for m in _HEADLINE if m in figures.metrics] or [m for m in _HEADLINE if m in _old_metrics(figures._raw)]
    parts = []
    for metric in shown:
        mean, std = figures.final(metric, "mean"), figures.final(metric, "std")
        parts.append(f"{metric} {mean:.3e} ± {std:.2e}" if mean is not None else f"{metric} -")
    return "final " + ", ".join(parts) if parts else "no final values"


def _samples(n: int) -> str:
    return f"{n} sample" + ("" if n == 1 else "s")


def _lost(lost: int, first: Optional[int]) -> str:
    if lost == 0:
        return "0 lost"
    return f"{lost} lost (first at step {first})"


def _stopped(precision: Mapping[str, Any]) -> str:
    """How a series run until precise stopped (summary.json's ``precision``)."""
    where = f"{precision['metric']} {precision['statistic']} at t = {precision['worst_t']:g} s"
    half = precision.get("half_width")
    half = "unbounded" if half is None else f"{half:.3g}"
    if precision.get("budget_stopped"):
        return (
            f"stopped at its budget of {_samples(precision['samples'])}, short of the target: "
            f"half-width {half} > {precision['target']:.3g} ({where})"
        )
    at = f"check {precision['check']} of {precision['checks']}"
    if precision.get("reached"):
        return f"precise at {at} (half-width {half} <= {precision['target']:.3g})"
    return f"not yet precise at {at} (half-width {half}, {where})"


@dataclass(repr=False)
class SeriesResult:
    """Per-step statistics of one series (``nominal``, ``parametric`` or ``random_matrix``).

    ``stats[metric][statistic]`` is an array over steps (NaN where no sample
    ran); ``n`` samples running, ``lost`` samples lost so far and
    ``redraws`` parameter redraws, per step; ``cond_mean`` and ``cond_max``
    the condition number of the nominal input matrix over the samples;
    ``first_lost_step`` the step at which the first sample was lost (None:
    none was); ``figures`` its figures of merit from the summary (final
    values and integrals of every metric, :class:`SeriesFigures`).
    """

    name: str
    n: np.ndarray
    lost: np.ndarray
    redraws: np.ndarray
    stats: dict[str, dict[str, np.ndarray]]
    cond_mean: np.ndarray
    cond_max: np.ndarray
    first_lost_step: Optional[int] = None
    figures: Optional[SeriesFigures] = None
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

    def line(self) -> str:
        """One line: ``random_matrix: 50 samples, 0 lost, final e_x 1.2e-04 ± 3.1e-06, e_phi ...``;
        for a run until precise, how it stopped: ``precise at check 3 of 12`` or
        ``stopped at its budget of 1000 samples, short of the target: ...``."""
        samples = int(self.n[0] + self.lost[0]) if len(self.n) else 0
        lost = int(self.lost[-1]) if len(self.lost) else 0
        line = f"{self.name}: {_samples(samples)}, {_lost(lost, self.first_lost_step)}"
        if self.precision is not None:
            line = f"{line}, {_stopped(self.precision)}"
        return line if self.figures is None else f"{line}, {_finals(self.figures)}"

    def __repr__(self) -> str:
        return f"<SeriesResult {self.line()}, {len(self.n)} steps>"

    __str__ = __repr__


@dataclass(repr=False)
class Schedule:
    """The dispersions the random-matrix series used at every step.

    ``sigma_m``, ``sigma_c``, ``sigma_e`` are arrays over steps; ``sigma_g``
    the gravity germ's, for a mechanism with gravity (a URDF robot; None for
    the built-ins, which have none); ``clamped`` counts, per step, how many of
    them were clamped to ``sigma_max``.
    """

    sigma_m: np.ndarray
    sigma_c: np.ndarray
    sigma_e: np.ndarray
    clamped: np.ndarray
    sigma_g: Optional[np.ndarray] = None

    def __repr__(self) -> str:
        names = ["sigma_m", "sigma_c", "sigma_e"] + (["sigma_g"] if self.sigma_g is not None else [])
        ranges = ", ".join(f"{n} {_range(getattr(self, n))}" for n in names)
        return f"<Schedule over {len(self.sigma_m)} steps: {ranges}; {int(self.clamped.sum())} clamped>"

    __str__ = __repr__


def _range(values: np.ndarray) -> str:
    if len(values) == 0 or np.isnan(values).all():
        return "-"
    low, high = np.nanmin(values), np.nanmax(values)
    return f"{low:.3g}" if low == high else f"{low:.3g}..{high:.3g}"


@dataclass(repr=False)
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

    def __repr__(self) -> str:
        study = self.summary.get("study", {})
        name = study.get("name") or "unnamed"
        where = f"server study {self.id}" if self.id else "in-process"
        kind = study.get("mechanism", {}).get("kind", "")
        t_end = self.t[-1] if len(self.t) else 0.0
        head = f"<Result of {name!r} ({where}): {kind}, {len(self.t)} steps to t = {t_end:g} s"
        return "\n".join([head] + [f"  {s.line()}" for s in self.series.values()]) + ">"

    __str__ = __repr__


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
    summary = json.loads(summary_json)
    figures = figures_of(summary)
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
            figures=figures.get(name),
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
            sigma_g=_f64(sigma["sigma_g"]) if sigma.get("sigma_g") is not None else None,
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
