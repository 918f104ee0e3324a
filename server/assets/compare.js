// The comparison page: two to six studies on one chart, one metric they
// all report. A study is told by its colour, a series by its dash, and the
// key under the chart says which is which (uPlot's own legend, which
// shows the values under the cursor, has only plain squares).
"use strict";

// Series dashes: nominal solid, parametric dashed, random_matrix dotted.
const DASHES = [[], [8, 4], [2, 3]];

function compareView(metrics, detail) {
  const q = query();
  const metric = q.get("metric");
  const spread = detail.default_metric && metrics.includes(detail.default_metric) ? detail.default_metric : metrics[0];
  return {
    metric: metrics.includes(metric) ? metric : spread,
    centre: STATS.includes(q.get("stat")) ? q.get("stat") : "mean",
    band: q.get("band") in BANDS ? q.get("band") : "p05_p95",
    log: q.get("log") === "1",
    hidden: new Set((q.get("hide") || "").split(",").filter(Boolean)),
  };
}

async function comparePage(main) {
  const ids = (query().get("ids") || "").split(",").map((s) => s.trim()).filter(Boolean);
  main.replaceChildren(el("h1", {}, "Compare"));
  if (ids.length < 2 || ids.length > 6) {
    main.append(el("p", {}, "Compare overlays two to six studies: pick them on the queue, or give ",
      el("code", {}, "?ids=1,2"), "."));
    return;
  }
  const details = [];
  for (const id of ids) {
    try {
      details.push(await api(`/api/studies/${encodeURIComponent(id)}`));
    } catch (e) {
      say(`study ${id}: ${e.message}`);
      return;
    }
  }
  const metrics = details[0].metrics.filter((m) => details.every((d) => d.metrics.includes(m)));
  if (!metrics.length) {
    main.append(el("p", {}, "These studies report no metric in common."));
    return;
  }
  const view = compareView(metrics, details[0]);
  const remember = () => setQuery({ metric: view.metric, stat: view.centre, band: view.band, log: view.log ? "1" : "",
    hide: [...view.hidden].join(",") });
  remember();
  const change = (field, reload) => (e) => {
    view[field] = e.target.type === "checkbox" ? e.target.checked : e.target.value;
    remember();
    if (reload) load(); else redraw();
  };
  const box = el("div", { class: "chart", id: "chart" });
  const chart = new Chart(box, 420);
  const seriesBox = el("span", { id: "series" });
  let loaded = [];
  main.append(
    el("ul", {}, details.map((d) => el("li", {}, el("a", { href: `/studies/${d.id}` }, `study ${d.id}`),
      ` · ${d.name || "(no name)"} · ${d.owner} · ${d.mechanism} · ${d.model} · `, stateBadge(d.state)))),
    el("div", { class: "controls" },
      el("label", {}, "Metric ", selectOf(metrics.map((m) => [m, axisOf(details[0], m)]), view.metric, change("metric", true), { id: "metric" })),
      el("label", {}, "Line ", selectOf(STATS.map((s) => [s, s]), view.centre, change("centre"), { id: "centre" })),
      el("label", {}, "Band ", selectOf(Object.entries(BANDS).map(([k, b]) => [k, b.label]), view.band, change("band"), { id: "band" })),
      el("label", {}, el("input", { type: "checkbox", id: "log", checked: view.log, onchange: change("log") }), "log scale"),
      seriesBox,
      el("button", { id: "save-chart", onclick: () => chart.save(`compare-${ids.join("-")}-${view.metric}.png`) }, "Save chart as PNG")),
    box);

  const studyLabel = (d) => `study ${d.id}${d.name ? " " + d.name : ""}`;

  function redraw() {
    const names = [...new Set(loaded.flatMap(({ cols }) => cols.series.map((s) => s.name)))];
    seriesBoxes(seriesBox, names, view, redraw);
    const band = BANDS[view.band];
    const axis = axisOf(details[0], view.metric);
    const spec = {
      series: [], bands: [], spanGaps: true, yLabel: axis, log: view.log,
      title: `Studies ${ids.join(", ")}: ${axis}, ${view.centre}${band.lo ? ` and ${band.label}` : ""}`,
    };
    // One table per study on its own time grid, joined on t.
    const tables = [];
    loaded.forEach(({ detail, cols }, k) => {
      const color = SPARE[k % SPARE.length];
      const style = (s) => ({ color, dash: DASHES[names.indexOf(s.name) % DASHES.length], prefix: `${studyLabel(detail)} · ${s.name}` });
      const one = lines(cols, { ...view, shown: (n) => !view.hidden.has(n) }, style);
      const offset = spec.series.length;
      spec.series.push(...one.spec.series);
      spec.bands.push(...one.spec.bands.map(([hi, lo, fill]) => [hi + offset, lo + offset, alpha(color, 0.12)]));
      tables.push(one.data);
    });
    const shownNames = names.filter((n) => !view.hidden.has(n));
    spec.keys = [
      ...loaded.map(({ detail }, k) => ({ label: studyLabel(detail), stroke: SPARE[k % SPARE.length],
        fill: band.lo ? alpha(SPARE[k % SPARE.length], 0.12) : null })),
      ...shownNames.map((n) => ({ label: `${n} (${["solid", "dashed", "dotted"][names.indexOf(n) % DASHES.length]})`,
        stroke: "#3c3f42", dash: DASHES[names.indexOf(n) % DASHES.length] })),
    ];
    spec.key = JSON.stringify([view.metric, view.centre, view.band, view.log, [...view.hidden], names]);
    chart.draw(spec, uPlot.join(tables));
  }

  async function load() {
    try {
      loaded = await Promise.all(details.map(async (detail) => ({
        detail,
        cols: await api(`/api/studies/${detail.id}/stats?${new URLSearchParams({ metric: view.metric, points: "2000" })}`),
      })));
    } catch (e) {
      say(`compare: ${e.message}`);
      return;
    }
    redraw();
  }
  await load();
}
