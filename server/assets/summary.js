// A succeeded study's summary (`summary.json`) as tables a person reads:
// the per-series figures, each metric's figures at the final step and
// integrated over t (with its unit), and, for a study run until precise,
// how many samples each series used and why it stopped.
"use strict";

// The statistics a metric's figures carry, in the order of stats.csv.
const FIGURES = ["mean", "std", "min", "max", "p05", "p50", "p95"];

function table(head, rows, attrs) {
  return el("div", { class: "wide" }, el("table", attrs || {},
    el("thead", {}, el("tr", {}, head.map((h, i) => el("th", { class: i ? "num" : null }, h)))),
    el("tbody", {}, rows.map((cells) => el("tr", {}, cells.map((c, i) => el("td", { class: i ? "num" : null }, c)))))));
}

// The figures every series has (samples, lost, the e_x fields, ...): the
// scalar fields, not the objects shown in tables of their own.
function seriesTable(s) {
  const keys = [...new Set(s.series.flatMap((x) => Object.keys(x)))]
    .filter((k) => k !== "series" && s.series.every((x) => x[k] == null || typeof x[k] !== "object"));
  return table(["series", ...keys], s.series.map((x) => [x.series, ...keys.map((k) => figure(x[k]))]), { id: "summary-series" });
}

// One row per series and metric: its statistics at the final step, then
// their integrals over t (the metric's unit times s).
function metricsTable(detail, s) {
  const rows = [];
  for (const x of s.series) {
    for (const [metric, f] of Object.entries(x.metrics || {})) {
      rows.push([x.series, axisOf(detail, metric),
        ...FIGURES.map((st) => figure(f[`final_${st}`])), figure(f.mean_integral), figure(f.std_integral)]);
    }
  }
  if (!rows.length) return null;
  const head = ["series", "metric [unit]", ...FIGURES.map((st) => `final ${st}`), "∫ mean dt", "∫ std dt"];
  return el("section", {}, el("h3", {}, "Each metric at the final step, and integrated over t ([unit] s)"),
    table(head, rows, { id: "summary-metrics" }));
}

// Why a series run until precise stopped.
function stopped(p) {
  const at = `check ${p.check} of ${p.checks}`;
  if (p.reached) return `reached the target at ${at}`;
  if (p.budget_stopped) return `stopped by the budget (max_samples) at ${at}, short of the target`;
  return `not reached at ${at}`;
}

// The per-check level, with its reason: the study's confidence is spent
// over the K checks of the grid, so each check's intervals hold with
// 1 − (1 − confidence)/K, and all of them together with the confidence.
function levelWords(p, confidence) {
  const c = confidence != null ? String(confidence) : "confidence";
  return `${p.level.toPrecision(4)} (1 − (1 − ${c})/${p.checks}: the ${c} confidence spent over ${p.checks} checks)`;
}

function worstWords(p) {
  const hw = p.half_width == null ? "unbounded" : p.half_width.toPrecision(3);
  return `${p.metric} ${p.statistic} ±${hw} against ${p.target.toPrecision(3)} at t = ${p.worst_t.toFixed(3)} s`;
}

function precisionTable(detail, s) {
  const rows = s.series.filter((x) => x.precision).map((x) => [x.series, x.precision.samples, stopped(x.precision),
    worstWords(x.precision), levelWords(x.precision, confidenceOf(detail))]);
  if (!rows.length) return null;
  return el("section", {}, el("h3", {}, "Run until precise: the samples each series used"),
    table(["series", "samples", "why it stopped", "worst half-width", "level of each check"], rows, { id: "summary-precision" }));
}

// The confidence asked for: the study's own, else the one its summary
// ran with (every default filled in); null while neither says.
function confidenceOf(detail) {
  const given = detail.study && detail.study.precision;
  const ran = detail.summary && detail.summary.study && detail.summary.study.precision;
  for (const p of [given, ran]) if (p && p.confidence != null) return p.confidence;
  return null;
}

function summaryTables(detail) {
  const s = detail.summary;
  return [
    seriesTable(s),
    metricsTable(detail, s),
    precisionTable(detail, s),
    el("p", {}, `seed ${s.seed}, ${s.steps} steps, ${s.sample_steps} sample-steps in ${s.wall_seconds.toFixed(2)} s `
      + `(${Math.round(s.sample_steps_per_second)} a second), ${s.clamped} clamped matrix-steps`),
  ].filter(Boolean);
}
