// A chart of per-step statistics: uPlot in a box, redrawn in place as its
// data grows, with a key that says what each colour and dash stands for,
// and a PNG that carries the title, the axes with their units and the key.
"use strict";

class Chart {
  constructor(box, height) {
    this.box = box;
    this.height = height;
    this.plot = null;
    this.key = "";
    this.spec = null;
    this.area = el("div", { class: "plot" });
    this.keys = el("div", { class: "keys" });
    box.replaceChildren(this.area, this.keys);
    new ResizeObserver(() => this.plot && this.plot.setSize(this.size())).observe(box);
  }

  size() {
    return { width: Math.max(this.box.clientWidth, 300), height: this.height };
  }

  // `spec`: { key, title, series: [{label, stroke, width, dash, bound}],
  // bands: [[hi, lo, fill]], yLabel, log, keys: [{label, stroke, dash, fill}] }.
  draw(spec, data) {
    this.spec = spec;
    if (!this.plot || spec.key !== this.key) {
      if (this.plot) this.plot.destroy();
      this.key = spec.key;
      const opts = {
        ...this.size(),
        scales: { x: { time: false }, y: spec.log ? { distr: 3 } : {} },
        series: [{ label: T_AXIS }, ...spec.series.map((s) => ({
          label: s.label, stroke: s.stroke, width: s.width || 1.5, dash: s.dash, spanGaps: !!spec.spanGaps,
          points: { show: false },
          value: (u, v) => (v == null ? "–" : Number(v).toPrecision(5)),
        }))],
        bands: (spec.bands || []).map(([hi, lo, fill]) => ({ series: [hi, lo], fill })),
        axes: [{ label: T_AXIS }, { label: spec.yLabel, size: 86, values: ticks }],
        legend: { live: true },
      };
      this.plot = new uPlot(opts, data, this.area);
      // A band's bounds are drawn but not listed: the legend names the lines.
      const rows = this.plot.root.querySelectorAll(".u-legend .u-series");
      spec.series.forEach((s, i) => { if (s.bound && rows[i + 1]) rows[i + 1].style.display = "none"; });
      this.keys.replaceChildren(...(spec.keys || []).map((k) => keyOf(k)));
    } else {
      this.plot.setData(data);
    }
    this.box.dataset.points = String(data[0].length);
    this.box.dataset.yLabel = spec.yLabel || "";
    this.box.dataset.xLabel = T_AXIS;
  }

  // The chart as a PNG: its title above, the plot (axes and units drawn
  // by uPlot on its canvas), and the key below it.
  image() {
    const plot = this.plot.ctx.canvas;
    const r = plot.width / this.plot.width || 1;
    const keys = (this.spec && this.spec.keys) || [];
    const pad = 12 * r, line = 20 * r, swatch = 28 * r;
    const out = document.createElement("canvas");
    const ctx = out.getContext("2d");
    ctx.font = `${13 * r}px system-ui, sans-serif`;
    // The key in rows that fit the plot's width.
    const rows = [[]];
    let x = pad;
    for (const k of keys) {
      const w = swatch + 6 * r + ctx.measureText(k.label).width + 18 * r;
      if (x + w > plot.width && rows[rows.length - 1].length) { rows.push([]); x = pad; }
      rows[rows.length - 1].push([k, x]);
      x += w;
    }
    const top = pad + 22 * r;
    out.width = plot.width;
    out.height = top + plot.height + (keys.length ? rows.length * line + pad : 0) + pad;
    ctx.fillStyle = "#ffffff";
    ctx.fillRect(0, 0, out.width, out.height);
    ctx.fillStyle = "#1d1f21";
    ctx.font = `600 ${15 * r}px system-ui, sans-serif`;
    ctx.fillText((this.spec && this.spec.title) || "", pad, pad + 14 * r);
    ctx.drawImage(plot, 0, top);
    ctx.font = `${13 * r}px system-ui, sans-serif`;
    rows.forEach((row, i) => {
      const y = top + plot.height + pad + i * line + line / 2;
      for (const [k, at] of row) {
        if (k.fill) { ctx.fillStyle = k.fill; ctx.fillRect(at, y - 6 * r, swatch, 12 * r); }
        ctx.strokeStyle = k.stroke;
        ctx.lineWidth = 2 * r;
        ctx.setLineDash((k.dash || []).map((d) => d * r));
        ctx.beginPath(); ctx.moveTo(at, y); ctx.lineTo(at + swatch, y); ctx.stroke();
        ctx.setLineDash([]);
        ctx.fillStyle = "#1d1f21";
        ctx.fillText(k.label, at + swatch + 6 * r, y + 4 * r);
      }
    });
    return out;
  }

  // Saves the PNG as `name`.
  save(name) {
    if (!this.plot) return;
    const link = el("a", { href: this.image().toDataURL("image/png"), download: name });
    document.body.append(link);
    link.click();
    link.remove();
  }
}

// One entry of a chart's key: a short line in its colour and dash (over a
// band's fill where it has one), and what it stands for.
function keyOf(k) {
  const svg = "http://www.w3.org/2000/svg";
  const icon = document.createElementNS(svg, "svg");
  icon.setAttribute("width", "30");
  icon.setAttribute("height", "12");
  if (k.fill) {
    const band = document.createElementNS(svg, "rect");
    for (const [a, v] of [["x", 0], ["y", 1], ["width", 30], ["height", 10], ["fill", k.fill]]) band.setAttribute(a, v);
    icon.append(band);
  }
  const stroke = document.createElementNS(svg, "line");
  for (const [a, v] of [["x1", 0], ["y1", 6], ["x2", 30], ["y2", 6], ["stroke", k.stroke], ["stroke-width", 2]]) {
    stroke.setAttribute(a, v);
  }
  if (k.dash && k.dash.length) stroke.setAttribute("stroke-dasharray", k.dash.join(" "));
  icon.append(stroke);
  return el("span", { class: "key", "data-key": k.label }, icon, k.label);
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

// The lines of `cols` (one metric's columns) for the series `shown` says
// to draw: each series' central statistic and, with a band, its two
// bounds and the fill between; `style(s, k)` gives a series' colour and dash.
function lines(cols, { shown, centre, band, log }, style) {
  const spec = { series: [], bands: [] };
  const data = [cols.t];
  cols.series.forEach((s, k) => {
    if (!shown(s.name)) return;
    const { color, dash, prefix } = style ? style(s, k) : { color: seriesColor(s.name, k), dash: undefined, prefix: s.name };
    spec.series.push({ label: `${prefix} ${centre}`, stroke: color, width: 2, dash });
    data.push(positive(s[centre], log));
    const b = BANDS[band];
    if (b && b.lo) {
      const n = cols.t.length;
      const hi = Array.from({ length: n }, (_, i) => b.hi(s, i));
      const lo = Array.from({ length: n }, (_, i) => b.lo(s, i));
      spec.series.push({ label: `${prefix} ${b.label} high`, stroke: alpha(color, 0.5), width: 1, dash, bound: true });
      data.push(positive(hi, log));
      spec.series.push({ label: `${prefix} ${b.label} low`, stroke: alpha(color, 0.5), width: 1, dash, bound: true });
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

// Empty columns to splice a stream into (a pilot's, which no reload has).
function emptyColumns(every) {
  return { every, bucket: 0, step: [], t: [], series: [], sigma: null, next_step: 0 };
}
