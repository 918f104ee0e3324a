// What every page of the dashboard shares: building elements with the DOM
// API (never from HTML text, so a study's name is only ever text), asking
// the server for JSON, the series' colours, and the words for numbers,
// times and states. The pages (queue.js, study.js, compare.js) and the
// chart (chart.js) build on it; app.js picks the page the address names.
"use strict";

// The series' colours (the browser tests look for them on the charts).
const COLORS = { nominal: "#3c3f42", parametric: "#1f5fbf", random_matrix: "#c0392b" };
// Studies on a comparison, and series beyond the three: hues far apart.
const SPARE = ["#2e8b57", "#8e44ad", "#d68910", "#16a085", "#7f8c8d", "#c71585"];
// The dispersions, named and coloured as `rmuq plot`'s schedule figure
// draws them: blue, orange, green and purple, no two alike.
const SIGMAS = [
  { key: "sigma_m", label: "σ_M (mass)", stroke: "#1f77b4" },
  { key: "sigma_c", label: "σ_C (Coriolis)", stroke: "#ff7f0e" },
  { key: "sigma_e", label: "σ_E (input)", stroke: "#2ca02c" },
  { key: "sigma_g", label: "σ_g (gravity)", stroke: "#9467bd" },
];
const BANDS = {
  p05_p95: { label: "p05–p95", lo: (s, i) => s.p05[i], hi: (s, i) => s.p95[i] },
  min_max: { label: "min–max", lo: (s, i) => s.min[i], hi: (s, i) => s.max[i] },
  std: { label: "mean ± std", lo: (s, i) => minus(s.mean[i], s.std[i]), hi: (s, i) => plus(s.mean[i], s.std[i]) },
  none: { label: "none" },
};
const STATS = ["mean", "p50", "std", "min", "max", "p05", "p95"];
const LIVE = new Set(["queued", "running"]);
const POLL_MS = 2000;
// The time axis of every chart, as the command line's figures label it.
const T_AXIS = "t [s]";

function minus(a, b) { return a == null || b == null ? null : a - b; }
function plus(a, b) { return a == null || b == null ? null : a + b; }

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

// A refusal or failure, shown above the page; `notice` for news that is no error.
function say(text, notice) {
  const box = document.getElementById("message");
  box.textContent = text || "";
  box.classList.toggle("notice", !!notice);
}

// What the next page should say (a study deleted on its own page).
function sayNext(text) {
  sessionStorage.setItem("rmuq-said", text);
}

function saidBefore() {
  const text = sessionStorage.getItem("rmuq-said");
  sessionStorage.removeItem("rmuq-said");
  if (text) say(text, true);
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

// Writes the view into the address, so that a link reproduces it.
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

// Cancel and delete, for whoever may (the server checks again). `deleted`
// runs instead of `done` once a delete went through.
function actions(line, done, deleted) {
  if (!line.may_change) return [];
  const act = (verb) => async () => {
    if (verb === "delete" && !confirm(`Delete study ${line.id} and its results?`)) return;
    try {
      await post(`/api/studies/${line.id}/${verb}`);
      say("");
    } catch (e) {
      say(`${verb} of study ${line.id}: ${e.message}`);
      done();
      return;
    }
    if (verb === "delete" && deleted) deleted(); else done();
  };
  if (LIVE.has(line.state)) return [el("button", { class: "danger", "data-action": "cancel", onclick: act("cancel") }, "Cancel")];
  return [el("button", { class: "danger", "data-action": "delete", onclick: act("delete") }, "Delete")];
}

function checkboxes(names, checked, onchange) {
  return names.map((name) => el("label", {},
    el("input", { type: "checkbox", value: name, checked: checked(name), onchange }), name));
}

function selectOf(options, value, onchange, attrs) {
  return el("select", { onchange, ...attrs }, options.map(([v, label]) => el("option", { value: v, selected: v === value }, label)));
}

// The axis label of `metric` among `detail`'s: `dev_x [m]`, from the same
// table as the command line's figures (the server sends it).
function axisOf(detail, metric) {
  const i = detail.metrics.indexOf(metric);
  return (detail.axes && detail.axes[i]) || metric;
}
