// One study's page: its facts, per-step lines and bands of any of its
// metrics (live while it runs, filling itself as the data arrive), the
// dispersions, lost samples, the summary, downloads, and for a study run
// until precise its pilot and check points (precise.js).
"use strict";

// The view a page opens on, from its address, else the one that shows the
// spread: the server's default metric (the deviations from the nominal
// sample, as `rmuq plot`'s uncertainty figure), mean and the p05–p95 band.
function studyView(detail) {
  const q = query();
  const metric = q.get("metric");
  return {
    metric: detail.metrics.includes(metric) ? metric : detail.default_metric || detail.metrics[0],
    centre: STATS.includes(q.get("centre")) ? q.get("centre") : "mean",
    band: q.get("band") in BANDS ? q.get("band") : "p05_p95",
    log: q.get("log") === "1",
    // Series unticked: every other one is drawn, those that arrive later too.
    hidden: new Set((q.get("hide") || "").split(",").filter(Boolean)),
  };
}

function viewQuery(view) {
  return { metric: view.metric, centre: view.centre, band: view.band, log: view.log ? "1" : "", hide: [...view.hidden].join(",") };
}

// The series box: one checkbox per series `names` has, ticked unless hidden.
function seriesBoxes(box, names, view, redraw) {
  if (box.dataset.names === names.join()) return;
  box.dataset.names = names.join();
  box.replaceChildren(...(names.length ? ["Series ", ...checkboxes(names, (n) => !view.hidden.has(n), (e) => {
    if (e.target.checked) view.hidden.delete(e.target.value); else view.hidden.add(e.target.value);
    setQuery(viewQuery(view));
    redraw();
  })] : []));
}

async function studyPage(main, id) {
  let detail = await api(`/api/studies/${id}`);
  const view = studyView(detail);
  setQuery(viewQuery(view));
  const precise = detail.study && detail.study.precision ? new Precise(detail) : null;
  let cols = null;
  let pilot = null;
  let events = null;

  const title = el("h1");
  const facts = el("dl", { class: "facts" });
  const buttons = el("span");
  const chartBox = el("div", { class: "chart", id: "chart" });
  const sigmaBox = el("div", { class: "chart", id: "sigma-chart" });
  const chart = new Chart(chartBox, 380);
  const sigmaChart = new Chart(sigmaBox, 220);
  const seriesBox = el("span", { id: "series" });
  const chartNote = el("p", { class: "note", id: "chart-note" });
  const lost = el("div", { id: "lost" });
  const summary = el("div", { id: "summary" });
  const downloads = el("ul", { id: "downloads" });
  const sigmaSection = el("section", { hidden: true }, el("h2", {}, "Dispersion schedule"), sigmaBox,
    el("button", { onclick: () => sigmaChart.save(`study-${id}-dispersions.png`) }, "Save chart as PNG"));
  const spec = el("pre");
  const change = (field, reload) => (e) => {
    view[field] = e.target.type === "checkbox" ? e.target.checked : e.target.value;
    setQuery(viewQuery(view));
    if (reload) load(); else redraw();
  };

  const controls = el("div", { class: "controls" },
    el("label", {}, "Metric ", selectOf(detail.metrics.map((m) => [m, axisOf(detail, m)]), view.metric, change("metric", true), { id: "metric" })),
    el("label", {}, "Line ", selectOf(STATS.map((s) => [s, s]), view.centre, change("centre"), { id: "centre" })),
    el("label", {}, "Band ", selectOf(Object.entries(BANDS).map(([k, b]) => [k, b.label]), view.band, change("band"), { id: "band" })),
    el("label", {}, el("input", { type: "checkbox", id: "log", checked: view.log, onchange: change("log") }), "log scale"),
    seriesBox,
    el("button", { id: "save-chart", onclick: () => chart.save(`study-${id}-${view.metric}.png`) }, "Save chart as PNG"));

  main.replaceChildren(...[title, facts, buttons, precise && precise.box, el("h2", {}, "Statistics per step"), controls,
    chartNote, chartBox, sigmaSection, el("h2", {}, "Lost samples"), lost, el("h2", {}, "Summary"), summary,
    el("h2", {}, "Downloads"), downloads,
    el("h2", {}, "Study"), el("details", {}, el("summary", {}, "as submitted, every default left out"), spec)].filter(Boolean));

  function showDetail() {
    const d = detail;
    if (precise) { precise.detail = d; precise.show(); }
    title.replaceChildren(`Study ${d.id}`, d.name ? ` · ${d.name}` : "");
    const rows = [
      ["state", stateBadge(d.state)], ["owner", d.owner], ["mechanism", `${d.mechanism} · ${d.model}`],
      ["samples", precise ? precise.samples() : d.samples], ["progress", precise ? precise.progress() : progress(d)],
      ["ETA", d.eta_seconds != null && !precise ? duration(d.eta_seconds) : ""],
      ["priority", d.priority], ["attempts", d.attempts], ["created", new Date(d.created * 1000).toLocaleString()],
    ];
    if (d.error) rows.push(["error", d.error]);
    facts.replaceChildren(...rows.flatMap(([k, v]) => [el("dt", {}, k), el("dd", { "data-fact": k }, v)]));
    const gone = () => {
      sayNext(`Deleted study ${d.id}${d.name ? ` (${d.name})` : ""} and its results.`);
      location.assign("/");
    };
    buttons.replaceChildren(...actions(d, reloadDetail, gone));
    spec.textContent = JSON.stringify(d.study, null, 2);
    showSummary();
    showDownloads();
  }

  function showSummary() {
    if (!detail.summary) {
      summary.replaceChildren(el("p", { class: "note" }, LIVE.has(detail.state)
        ? "The summary comes when the study has succeeded." : "This study has no summary: it did not succeed."));
      return;
    }
    summary.replaceChildren(...summaryTables(detail));
  }

  function showDownloads() {
    const link = (file, label) => el("li", {}, el("a", { href: `/api/studies/${id}/${file}`, download: "" }, label));
    const items = [link("stats.csv", "stats.csv (every step, series and metric)")];
    if (cols && cols.sigma) items.push(link("schedule.csv", "schedule.csv (the dispersions)"));
    if (detail.summary) items.push(link("summary.json", "summary.json"));
    items.push(el("li", { class: "note" }, "Figures: the server draws none. ",
      el("code", {}, `rmuq plot ${id} --out fig.png`), " draws them from this study; the charts above save as PNG."));
    downloads.replaceChildren(...items);
  }

  function showLost() {
    if (!cols || !cols.series.length) { lost.replaceChildren(el("p", { class: "note" }, "No step yet.")); return; }
    const last = cols.t.length - 1;
    const first = detail.summary ? Object.fromEntries(detail.summary.series.map((s) => [s.series, s.first_lost_step])) : {};
    lost.replaceChildren(el("table", {},
      el("thead", {}, el("tr", {}, ["series", "running", "lost", "first lost at step"].map((h) => el("th", {}, h)))),
      el("tbody", {}, cols.series.map((s) => el("tr", { "data-series": s.name }, el("td", {}, s.name),
        el("td", { class: "num" }, s.n[last]), el("td", { class: "num" }, s.lost[last]),
        el("td", { class: "num" }, first[s.name] ?? (s.lost[last] > 0 ? "?" : "–")))))));
  }

  function redraw() {
    if (!cols) return;
    // The final statistics once there are any, else a pilot's preview.
    const previewing = !cols.series.length && pilot && pilot.series.length;
    const shown = previewing ? pilot : cols;
    chartBox.dataset.pilot = previewing ? "1" : "";
    // The most pilot points this page drew (a test reads it after the fact).
    if (previewing) chartBox.dataset.pilotPoints = String(Math.max(Number(chartBox.dataset.pilotPoints || 0), pilot.t.length));
    chartNote.textContent = previewing
      ? `A preview: the pilot's first ${detail.samples} samples. The final statistics replace it once every series has stopped.`
      : "";
    seriesBoxes(seriesBox, shown.series.map((s) => s.name), view, redraw);
    const { spec: lineSpec, data } = lines(shown, { ...view, shown: (n) => !view.hidden.has(n) });
    const axis = axisOf(detail, view.metric);
    lineSpec.key = JSON.stringify([view.metric, view.centre, view.band, view.log, [...view.hidden], previewing,
      shown.series.map((s) => s.name)]);
    lineSpec.yLabel = axis;
    lineSpec.log = view.log;
    lineSpec.title = `Study ${detail.id}${detail.name ? " · " + detail.name : ""}: ${axis}, ${view.centre}`
      + (BANDS[view.band].lo ? ` and ${BANDS[view.band].label}` : "") + (previewing ? " (pilot preview)" : "");
    lineSpec.keys = shown.series.filter((s) => !view.hidden.has(s.name)).map((s) => {
      const color = seriesColor(s.name, shown.series.indexOf(s));
      return { label: `${s.name} ${view.centre}${BANDS[view.band].lo ? `, ${BANDS[view.band].label}` : ""}`, stroke: color,
        fill: BANDS[view.band].lo ? alpha(color, 0.15) : null };
    });
    chart.draw(lineSpec, data);
    chartBox.dataset.nextStep = String(cols.next_step);
    if (cols.sigma && cols.sigma.sigma_m.length) {
      sigmaSection.hidden = false;
      const used = SIGMAS.filter((s) => cols.sigma[s.key].some((v) => v != null));
      sigmaChart.draw({
        key: used.map((s) => s.key).join(), yLabel: "dispersion σ [-]", title: `Study ${detail.id}: the dispersions`,
        series: used.map((s) => ({ label: s.label, stroke: s.stroke, width: 2 })),
        keys: used.map((s) => ({ label: s.label, stroke: s.stroke })),
      }, [cols.t, ...used.map((s) => cols.sigma[s.key])]);
    }
    showLost();
  }

  async function reloadDetail() {
    try {
      detail = await api(`/api/studies/${id}`);
      showDetail();
    } catch (e) {
      say(`study ${id}: ${e.message}`);
    }
  }

  function follow() {
    if (events) events.close();
    events = null;
    if (!LIVE.has(detail.state)) return;
    const params = new URLSearchParams({ metric: view.metric, every: String(cols.every), from: String(cols.next_step) });
    events = new EventSource(`/api/studies/${id}/events?${params}`);
    events.addEventListener("window", (e) => {
      if (!splice(cols, JSON.parse(e.data))) { load(); return; }
      redraw();
    });
    events.addEventListener("pilot", (e) => {
      if (!pilot) pilot = emptyColumns(cols.every);
      if (splice(pilot, JSON.parse(e.data))) redraw();
    });
    events.addEventListener("precision", (e) => {
      if (precise) { precise.check(JSON.parse(e.data).series); showDetail(); }
    });
    events.addEventListener("state", (e) => {
      const s = JSON.parse(e.data);
      if (s.state && s.state !== detail.state) reloadDetail();
    });
    const ended = () => { if (events) events.close(); events = null; reloadDetail(); };
    events.addEventListener("summary", ended);
    events.addEventListener("end", ended);
    events.addEventListener("error", (e) => {
      if (e.data) { say(`study ${id}: ${JSON.parse(e.data).error}`); ended(); }
    });
  }

  async function load() {
    try {
      cols = await api(`/api/studies/${id}/stats?${new URLSearchParams({ metric: view.metric, points: "2000" })}`);
    } catch (e) {
      say(`study ${id}: ${e.message}`);
      return;
    }
    pilot = null;
    redraw();
    showDownloads();
    follow();
  }

  showDetail();
  await load();
  setInterval(() => { if (LIVE.has(detail.state)) reloadDetail(); }, POLL_MS * 2);
}
