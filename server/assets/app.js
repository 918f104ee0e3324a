// The dashboard's pages: the queue, one study (live while it runs) and a
// comparison of studies. The server sends data only (JSON columns and
// Server-Sent Events); this script builds every element with the DOM API
// (never from HTML text, so a study's name is only ever text) and draws the
// charts with uPlot. Metric and series names come from the data: nothing
// here knows which metrics a mechanism reports.
"use strict";

const COLORS = { nominal: "#3c3f42", parametric: "#1f5fbf", random_matrix: "#c0392b" };
const SPARE = ["#2e8b57", "#8e44ad", "#d68910", "#16a085", "#7f8c8d", "#c71585"];
const BANDS = {
  p05_p95: { label: "p05–p95", lo: (s, i) => s.p05[i], hi: (s, i) => s.p95[i] },
  min_max: { label: "min–max", lo: (s, i) => s.min[i], hi: (s, i) => s.max[i] },
  std: { label: "mean ± std", lo: (s, i) => minus(s.mean[i], s.std[i]), hi: (s, i) => plus(s.mean[i], s.std[i]) },
  none: { label: "none" },
};
const STATS = ["mean", "p50", "std", "min", "max", "p05", "p95"];
const LIVE = new Set(["queued", "running"]);
const POLL_MS = 2000;

function minus(a, b) { return a == null || b == null ? null : a - b; }
function plus(a, b) { return a == null || b == null ? null : a + b; }

// ---------------------------------------------------------------- helpers

function el(tag, attrs, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (v == null || v === false) continue;
    if (k === "class") e.className = v;
    else if (k.startsWith("on")) e.addEventListener(k.slice(2), v);
    else if (k in e && typeof v !== "string") e[k] = v;
    else e.setAttribute(k, v === true ? "" : v);
  }
  for (const c of children.flat()) {
    if (c == null || c === false) continue;
    e.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return e;
}

function say(text) {
  document.getElementById("message").textContent = text || "";
}

async function api(path, options) {
  const response = await fetch(path, { credentials: "same-origin", ...options });
  if (response.status === 401) {
    location.assign("/login");
    throw new Error("signed out");
  }
  const body = await response.json().catch(() => ({}));
  if (!response.ok) throw new Error(body.error || `${response.status} ${response.statusText}`);
  return body;
}

const post = (path) => api(path, { method: "POST" });

function seriesColor(name, k) {
  return COLORS[name] || SPARE[k % SPARE.length];
}

function alpha(hex, a) {
  const n = parseInt(hex.slice(1), 16);
  return `rgba(${n >> 16}, ${(n >> 8) & 255}, ${n & 255}, ${a})`;
}

function duration(seconds) {
  if (seconds == null || !isFinite(seconds)) return "";
  const s = Math.round(seconds);
  if (s < 60) return `${s} s`;
  if (s < 3600) return `${Math.floor(s / 60)} min ${s % 60} s`;
  if (s < 86400) return `${Math.floor(s / 3600)} h ${Math.floor((s % 3600) / 60)} min`;
  return `${Math.floor(s / 86400)} d ${Math.floor((s % 86400) / 3600)} h`;
}

// A number as a table shows it: counts whole, measurements to six figures.
function figure(v) {
  if (v == null) return "–";
  if (typeof v !== "number") return String(v);
  return Number.isInteger(v) ? String(v) : v.toPrecision(6);
}

function age(unix) {
  return duration(Date.now() / 1000 - unix) + " ago";
}

function stateBadge(state) {
  return el("span", { class: `state ${state}` }, state);
}

function progress(line) {
  const total = Math.max(line.total_steps, 1);
  return el("span", {},
    el("progress", { max: total, value: line.steps_done }), " ",
    `${line.steps_done}/${line.total_steps}`);
}

function query() {
  return new URLSearchParams(location.search);
}

function setQuery(params) {
  const q = query();
  for (const [k, v] of Object.entries(params)) {
    if (v == null || v === "") q.delete(k); else q.set(k, v);
  }
  history.replaceState(null, "", `${location.pathname}?${q}`);
}

async function showMe() {
  const me = await api("/api/me");
  document.getElementById("me").textContent =
    `${me.owner}${me.admin ? " (admin)" : ""} · sees ${me.visibility === "all" ? "every study" : "own studies"}`;
  return me;
}

// Cancel and delete, for whoever may (the server checks again).
function actions(line, done) {
  if (!line.may_change) return [];
  const act = (verb) => async () => {
    if (verb === "delete" && !confirm(`Delete study ${line.id} and its results?`)) return;
    try {
      await post(`/api/studies/${line.id}/${verb}`);
      say("");
    } catch (e) {
      say(`${verb} of study ${line.id}: ${e.message}`);
    }
    done();
  };
  if (LIVE.has(line.state)) return [el("button", { class: "danger", "data-action": "cancel", onclick: act("cancel") }, "Cancel")];
  return [el("button", { class: "danger", "data-action": "delete", onclick: act("delete") }, "Delete")];
}

// ------------------------------------------------------------------ chart

// A chart in `box`, redrawn in place as its data grows.
class Chart {
  constructor(box, height) {
    this.box = box;
    this.height = height;
    this.plot = null;
    this.key = "";
    new ResizeObserver(() => this.plot && this.plot.setSize(this.size())).observe(box);
  }

  size() {
    return { width: Math.max(this.box.clientWidth, 300), height: this.height };
  }

  // `spec`: { key, series: [{label, stroke, width, dash, fill}], bands: [[hi, lo, fill]], yLabel, log, xLabel }.
  draw(spec, data) {
    if (!this.plot || spec.key !== this.key) {
      if (this.plot) this.plot.destroy();
      this.key = spec.key;
      const opts = {
        ...this.size(),
        scales: { x: { time: false }, y: spec.log ? { distr: 3 } : {} },
        series: [{ label: spec.xLabel || "t (s)" }, ...spec.series.map((s) => ({
          label: s.label, stroke: s.stroke, width: s.width || 1.5, dash: s.dash, spanGaps: !!spec.spanGaps,
          points: { show: false },
          value: (u, v) => (v == null ? "–" : Number(v).toPrecision(5)),
        }))],
        bands: (spec.bands || []).map(([hi, lo, fill]) => ({ series: [hi, lo], fill })),
        axes: [{ label: spec.xLabel || "t (s)" }, { label: spec.yLabel, size: 80, values: ticks }],
        legend: { live: true },
      };
      this.plot = new uPlot(opts, data, this.box);
      // A band's bounds are drawn but not listed: the legend names the lines.
      const rows = this.plot.root.querySelectorAll(".u-legend .u-series");
      spec.series.forEach((s, i) => { if (s.bound && rows[i + 1]) rows[i + 1].style.display = "none"; });
    } else {
      this.plot.setData(data);
    }
    this.box.dataset.points = String(data[0].length);
  }

  // A PNG of the chart's canvas, named `name`.
  save(name) {
    if (!this.plot) return;
    const link = el("a", { href: this.plot.ctx.canvas.toDataURL("image/png"), download: name });
    document.body.append(link);
    link.click();
    link.remove();
  }
}

// Tick labels with as many figures as tell neighbours apart: a spread of
// 1e-4 m around 0.141 m reads 0.14105, 0.14110, not 0.141 eight times.
function ticks(u, splits) {
  if (splits.length < 2) return splits.map(String);
  const step = Math.abs(splits[1] - splits[0]) || 1;
  const big = Math.max(...splits.map(Math.abs)) || step;
  const figures = Math.min(12, Math.max(2, Math.ceil(Math.log10(big / step)) + 1));
  return splits.map((v) => String(Number(v.toPrecision(figures))));
}

// Values a log axis can show: not zero, not negative.
function positive(values, log) {
  return log ? values.map((v) => (v != null && v > 0 ? v : null)) : values;
}

// The lines of `cols` (one metric's columns) for `visible` series: each
// series' central statistic and, with a band, its two bounds and the fill between.
function lines(cols, { visible, centre, band, log }) {
  const spec = { series: [], bands: [] };
  const data = [cols.t];
  cols.series.forEach((s, k) => {
    if (!visible.has(s.name)) return;
    const color = seriesColor(s.name, k);
    spec.series.push({ label: `${s.name} ${centre}`, stroke: color, width: 2 });
    data.push(positive(s[centre], log));
    const b = BANDS[band];
    if (b && b.lo) {
      const n = cols.t.length;
      const hi = Array.from({ length: n }, (_, i) => b.hi(s, i));
      const lo = Array.from({ length: n }, (_, i) => b.lo(s, i));
      spec.series.push({ label: `${s.name} ${b.label} high`, stroke: alpha(color, 0.5), width: 1, bound: true });
      data.push(positive(hi, log));
      spec.series.push({ label: `${s.name} ${b.label} low`, stroke: alpha(color, 0.5), width: 1, bound: true });
      data.push(positive(lo, log));
      spec.bands.push([data.length - 2, data.length - 1, alpha(color, 0.15)]);
    }
  });
  return { spec, data };
}

// Appends a live update (`upd`, from its first bucket on) to `cols`: the
// bucket both hold is replaced, later ones are added.
function splice(cols, upd) {
  if (!cols.step.length) cols.bucket = upd.bucket;
  const at = upd.bucket - cols.bucket;
  if (at < 0 || at > cols.step.length) return false;
  const cut = (a, b) => { a.length = at; for (const x of b) a.push(x); };
  cut(cols.step, upd.step);
  cut(cols.t, upd.t);
  for (const u of upd.series) {
    let s = cols.series.find((c) => c.name === u.name);
    if (!s) {
      s = { name: u.name };
      for (const k of [...STATS, "n", "lost"]) s[k] = new Array(at).fill(null);
      cols.series.push(s);
    }
    for (const k of [...STATS, "n", "lost"]) cut(s[k], u[k]);
  }
  if (upd.sigma) {
    if (!cols.sigma) cols.sigma = { sigma_m: [], sigma_c: [], sigma_e: [], sigma_g: [], clamped: [] };
    for (const k of Object.keys(upd.sigma)) cut(cols.sigma[k], upd.sigma[k]);
  }
  cols.next_step = upd.next_step;
  return true;
}

function checkboxes(names, checked, onchange) {
  return names.map((name) => el("label", {},
    el("input", { type: "checkbox", value: name, checked: checked.has(name), onchange }), name));
}

function selectOf(options, value, onchange, attrs) {
  return el("select", { onchange, ...attrs }, options.map(([v, label]) => el("option", { value: v, selected: v === value }, label)));
}

// ------------------------------------------------------------------ queue

async function queuePage(main, me) {
  const q = query();
  const state = { owner: q.get("owner") || "", state: q.get("state") || "", selected: new Set() };
  const owners = new Set([me.owner]);
  const body = el("tbody");
  const compare = el("button", {
    id: "compare", disabled: true,
    onclick: () => location.assign(`/compare?ids=${[...state.selected].join(",")}`),
  }, "Compare selected");
  const ownerSelect = el("select", { id: "owner-filter", onchange: (e) => { state.owner = e.target.value; setQuery({ owner: state.owner }); refresh(); } });
  const fillOwners = () => {
    ownerSelect.replaceChildren(el("option", { value: "" }, "everyone"),
      ...[...owners].sort().map((o) => el("option", { value: o, selected: o === state.owner }, o)));
  };
  const stateSelect = selectOf(
    [["", "any"], ...["queued", "running", "succeeded", "failed", "cancelled"].map((s) => [s, s])],
    state.state,
    (e) => { state.state = e.target.value; setQuery({ state: state.state }); refresh(); },
    { id: "state-filter" });
  main.replaceChildren(
    el("h1", {}, "Queue"),
    el("div", { class: "controls" },
      el("label", {}, "Owner ", ownerSelect), el("label", {}, "State ", stateSelect), compare,
      el("span", { class: "note" }, "select 2 to 6 studies to overlay them")),
    el("table", { id: "queue" },
      el("thead", {}, el("tr", {}, ["", "id", "name", "owner", "state", "mechanism", "progress", "ETA", "priority", "age", ""]
        .map((h) => el("th", {}, h)))),
      body),
    el("p", { class: "note", id: "more" }));
  fillOwners();

  const pick = (id) => (e) => {
    if (e.target.checked) state.selected.add(id); else state.selected.delete(id);
    compare.disabled = state.selected.size < 2 || state.selected.size > 6;
  };
  async function refresh() {
    const params = new URLSearchParams({ owner: state.owner, state: state.state, limit: "500" });
    let listing;
    try {
      listing = await api(`/api/studies?${params}`);
    } catch (e) {
      say(`the queue: ${e.message}`);
      return;
    }
    const before = owners.size;
    listing.studies.forEach((s) => owners.add(s.owner));
    if (owners.size !== before) fillOwners();
    body.replaceChildren(...listing.studies.map((s) => el("tr", { "data-id": s.id, "data-state": s.state },
      el("td", {}, el("input", { type: "checkbox", checked: state.selected.has(s.id), onchange: pick(s.id), "aria-label": `select ${s.id}` })),
      el("td", { class: "num" }, el("a", { href: `/studies/${s.id}` }, s.id)),
      el("td", { class: "name" }, s.name || el("span", { class: "note" }, "(no name)")),
      el("td", {}, s.owner),
      el("td", {}, stateBadge(s.state)),
      el("td", {}, `${s.mechanism} · ${s.model}`),
      el("td", {}, progress(s)),
      el("td", { class: "num" }, s.eta_seconds != null ? duration(s.eta_seconds) : ""),
      el("td", { class: "num" }, s.priority),
      el("td", {}, age(s.created)),
      el("td", {}, actions(s, refresh)))));
    document.getElementById("more").textContent = listing.more ? "More studies pass the filter than are listed: narrow it." : "";
  }
  await refresh();
  setInterval(refresh, POLL_MS);
}

// ------------------------------------------------------------------ study

async function studyPage(main, id) {
  let detail = await api(`/api/studies/${id}`);
  const q = query();
  const view = {
    metric: detail.metrics.includes(q.get("metric")) ? q.get("metric") : detail.metrics[0],
    centre: q.get("centre") || "mean",
    band: q.get("band") || "p05_p95",
    log: q.get("log") === "1",
    visible: null,
  };
  let cols = null;
  let events = null;

  const title = el("h1");
  const facts = el("dl", { class: "facts" });
  const buttons = el("span");
  const chartBox = el("div", { class: "chart", id: "chart" });
  const sigmaBox = el("div", { class: "chart", id: "sigma-chart" });
  const chart = new Chart(chartBox, 380);
  const sigmaChart = new Chart(sigmaBox, 220);
  const seriesBox = el("span", { id: "series" });
  const lost = el("div", { id: "lost" });
  const summary = el("div", { id: "summary" });
  const downloads = el("ul", { id: "downloads" });
  const sigmaSection = el("section", { hidden: true }, el("h2", {}, "Dispersion schedule"), sigmaBox);
  const spec = el("pre");

  const controls = el("div", { class: "controls" },
    el("label", {}, "Metric ", selectOf(detail.metrics.map((m) => [m, m]), view.metric,
      (e) => { view.metric = e.target.value; setQuery({ metric: view.metric }); load(); }, { id: "metric" })),
    el("label", {}, "Line ", selectOf(STATS.map((s) => [s, s]), view.centre,
      (e) => { view.centre = e.target.value; setQuery({ centre: view.centre }); redraw(); }, { id: "centre" })),
    el("label", {}, "Band ", selectOf(Object.entries(BANDS).map(([k, b]) => [k, b.label]), view.band,
      (e) => { view.band = e.target.value; setQuery({ band: view.band }); redraw(); }, { id: "band" })),
    el("label", {}, el("input", { type: "checkbox", id: "log", checked: view.log,
      onchange: (e) => { view.log = e.target.checked; setQuery({ log: view.log ? "1" : "" }); redraw(); } }), "log scale"),
    seriesBox,
    el("button", { onclick: () => chart.save(`study-${id}-${view.metric}.png`) }, "Save chart as PNG"));

  main.replaceChildren(title, facts, buttons, el("h2", {}, "Statistics per step"), controls, chartBox,
    sigmaSection, el("h2", {}, "Lost samples"), lost, el("h2", {}, "Summary"), summary,
    el("h2", {}, "Downloads"), downloads,
    el("h2", {}, "Study"), el("details", {}, el("summary", {}, "as submitted, every default left out"), spec));

  function showDetail() {
    const d = detail;
    title.replaceChildren(`Study ${d.id}`, d.name ? ` · ${d.name}` : "");
    const rows = [
      ["state", stateBadge(d.state)], ["owner", d.owner], ["mechanism", `${d.mechanism} · ${d.model}`],
      ["samples", d.samples], ["progress", progress(d)],
      ["ETA", d.eta_seconds != null ? duration(d.eta_seconds) : ""],
      ["priority", d.priority], ["attempts", d.attempts], ["created", new Date(d.created * 1000).toLocaleString()],
    ];
    if (d.error) rows.push(["error", d.error]);
    facts.replaceChildren(...rows.flatMap(([k, v]) => [el("dt", {}, k), el("dd", { "data-fact": k }, v)]));
    buttons.replaceChildren(...actions(d, reloadDetail));
    spec.textContent = JSON.stringify(d.study, null, 2);
    showSummary();
    showDownloads();
  }

  function showSummary() {
    const s = detail.summary;
    if (!s) {
      summary.replaceChildren(el("p", { class: "note" }, LIVE.has(detail.state)
        ? "The summary comes when the study has succeeded." : "This study has no summary: it did not succeed."));
      return;
    }
    const keys = [...new Set(s.series.flatMap((x) => Object.keys(x)))].filter((k) => k !== "series");
    summary.replaceChildren(
      el("table", {}, el("thead", {}, el("tr", {}, el("th", {}, "series"), keys.map((k) => el("th", { class: "num" }, k)))),
        el("tbody", {}, s.series.map((x) => el("tr", {}, el("td", {}, x.series),
          keys.map((k) => el("td", { class: "num" }, figure(x[k]))))))),
      el("p", {}, `seed ${s.seed}, ${s.steps} steps, ${s.sample_steps} sample-steps in ${s.wall_seconds.toFixed(2)} s `
        + `(${Math.round(s.sample_steps_per_second)} a second), ${s.clamped} clamped matrix-steps`));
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
    if (!view.visible) view.visible = new Set(cols.series.map((s) => s.name));
    if (!seriesBox.childElementCount && cols.series.length) {
      seriesBox.replaceChildren("Series ", ...checkboxes(cols.series.map((s) => s.name), view.visible, (e) => {
        if (e.target.checked) view.visible.add(e.target.value); else view.visible.delete(e.target.value);
        redraw();
      }));
    }
    const { spec: lineSpec, data } = lines(cols, view);
    lineSpec.key = JSON.stringify([view.metric, view.centre, view.band, view.log, [...view.visible]]);
    lineSpec.yLabel = view.metric;
    lineSpec.log = view.log;
    chart.draw(lineSpec, data);
    chartBox.dataset.nextStep = String(cols.next_step);
    if (cols.sigma && cols.sigma.sigma_m.length) {
      sigmaSection.hidden = false;
      const names = ["sigma_m", "sigma_c", "sigma_e", "sigma_g"].filter((k) => cols.sigma[k].some((v) => v != null));
      sigmaChart.draw({ key: names.join(), yLabel: "dispersion", series: names.map((k, i) => ({ label: k, stroke: SPARE[i], width: 2 })) },
        [cols.t, ...names.map((k) => cols.sigma[k])]);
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
    redraw();
    showDownloads();
    follow();
  }

  showDetail();
  await load();
  setInterval(() => { if (LIVE.has(detail.state)) reloadDetail(); }, POLL_MS * 2);
}

// ---------------------------------------------------------------- compare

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
  const q = query();
  const view = {
    metric: metrics.includes(q.get("metric")) ? q.get("metric") : metrics[0],
    centre: STATS.includes(q.get("stat")) ? q.get("stat") : "mean",
    band: q.get("band") || "none",
    log: q.get("log") === "1",
    visible: null,
  };
  const box = el("div", { class: "chart", id: "chart" });
  const chart = new Chart(box, 420);
  const seriesBox = el("span", { id: "series" });
  let loaded = [];
  main.append(
    el("ul", {}, details.map((d) => el("li", {}, el("a", { href: `/studies/${d.id}` }, `study ${d.id}`),
      ` · ${d.name || "(no name)"} · ${d.owner} · ${d.mechanism} · ${d.model} · `, stateBadge(d.state)))),
    el("div", { class: "controls" },
      el("label", {}, "Metric ", selectOf(metrics.map((m) => [m, m]), view.metric,
        (e) => { view.metric = e.target.value; setQuery({ metric: view.metric }); load(); }, { id: "metric" })),
      el("label", {}, "Line ", selectOf(STATS.map((s) => [s, s]), view.centre,
        (e) => { view.centre = e.target.value; setQuery({ stat: view.centre }); redraw(); }, { id: "centre" })),
      el("label", {}, "Band ", selectOf(Object.entries(BANDS).map(([k, b]) => [k, b.label]), view.band,
        (e) => { view.band = e.target.value; setQuery({ band: view.band }); redraw(); }, { id: "band" })),
      el("label", {}, el("input", { type: "checkbox", id: "log", checked: view.log,
        onchange: (e) => { view.log = e.target.checked; setQuery({ log: view.log ? "1" : "" }); redraw(); } }), "log scale"),
      seriesBox,
      el("button", { onclick: () => chart.save(`compare-${ids.join("-")}-${view.metric}.png`) }, "Save chart as PNG")),
    box);

  function redraw() {
    const names = [...new Set(loaded.flatMap(({ cols }) => cols.series.map((s) => s.name)))];
    if (!view.visible) view.visible = new Set(names);
    if (!seriesBox.childElementCount) {
      seriesBox.replaceChildren("Series ", ...checkboxes(names, view.visible, (e) => {
        if (e.target.checked) view.visible.add(e.target.value); else view.visible.delete(e.target.value);
        redraw();
      }));
    }
    // One table per study on its own time grid, joined on t.
    const spec = { series: [], bands: [], spanGaps: true, yLabel: view.metric, log: view.log };
    const tables = [];
    let column = 1;
    loaded.forEach(({ detail, cols }, k) => {
      const one = lines(cols, view);
      const color = SPARE[k % SPARE.length];
      const dash = [[], [6, 3], [2, 2]];
      let s = 0;
      cols.series.forEach((x) => {
        if (!view.visible.has(x.name)) return;
        const label = `study ${detail.id}${detail.name ? " " + detail.name : ""} · ${x.name}`;
        const seriesDash = dash[names.indexOf(x.name) % dash.length];
        spec.series.push({ label: `${label} ${view.centre}`, stroke: color, width: 2, dash: seriesDash });
        if (BANDS[view.band].lo) {
          spec.series.push({ label: `${label} ${BANDS[view.band].label} high`, stroke: alpha(color, 0.4), width: 1, dash: seriesDash, bound: true });
          spec.series.push({ label: `${label} ${BANDS[view.band].label} low`, stroke: alpha(color, 0.4), width: 1, dash: seriesDash, bound: true });
          spec.bands.push([column + s + 1, column + s + 2, alpha(color, 0.12)]);
          s += 3;
        } else {
          s += 1;
        }
      });
      column += s;
      tables.push(one.data);
    });
    spec.key = JSON.stringify([view.metric, view.centre, view.band, view.log, [...view.visible]]);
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

// ------------------------------------------------------------------- main

async function main() {
  const box = document.getElementById("main");
  try {
    const me = await showMe();
    const path = location.pathname;
    const study = path.match(/^\/studies\/(\d+)$/);
    if (study) await studyPage(box, study[1]);
    else if (path === "/compare") await comparePage(box);
    else await queuePage(box, me);
  } catch (e) {
    say(e.message);
  }
}

main();
