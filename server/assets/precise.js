// A study run until precise, live: its pilot first (a preview of the first
// `samples` samples, drawn until the final statistics come), then each
// check point as the engine takes it (the samples each series has so far,
// its worst half-width against the target, and the confidence each check
// spends), and at the end the samples each series used and why it stopped.
"use strict";

class Precise {
  constructor(detail) {
    this.detail = detail;
    this.last = null;
    this.status = el("p", { id: "precise-status" });
    this.now = el("div", { id: "precise-now" });
    this.log = el("ol", { id: "checks" });
    this.box = el("section", { id: "precise" }, el("h2", {}, "Run until precise"), this.status, this.now,
      el("details", { open: true }, el("summary", {}, "every check point so far"), this.log));
    this.show();
  }

  // A check point's findings (the `precision` event's `series`).
  check(series) {
    this.last = series;
    const words = series.map((p) => `${p.series} ${p.samples} samples, ${worstWords(p)}${p.reached ? " (reached)" : ""}`);
    const first = series[0];
    this.log.append(el("li", { "data-check": first.check }, `check ${first.check} of ${first.checks}: ${words.join("; ")}`));
    this.show();
  }

  // What the facts box says of the samples: the pilot, then each series' own.
  samples() {
    const pilot = this.detail.samples;
    const summary = this.detail.summary;
    const used = summary ? summary.series.filter((s) => s.precision).map((s) => [s.series, s.samples])
      : (this.last || []).map((p) => [p.series, p.samples]);
    if (!used.length) return `pilot ${pilot}`;
    return `pilot ${pilot}; ${used.map(([name, n]) => `${name} ${n}`).join(", ")}${summary ? "" : " so far"}`;
  }

  // The progress a facts box shows instead of steps, which a run until
  // precise stores only once every series is done.
  progress() {
    if (this.detail.summary) return "done";
    if (!LIVE.has(this.detail.state)) return this.detail.state;
    if (!this.last) return this.detail.state === "queued" ? "waiting for a slot" : "pilot running";
    const p = this.last[0];
    return el("span", {}, el("progress", { max: p.checks, value: p.check }), ` check ${p.check} of ${p.checks}`);
  }

  show() {
    const d = this.detail;
    const done = d.summary && d.summary.series.filter((s) => s.precision);
    if (done && done.length) {
      this.status.textContent = "Every series has stopped:";
      this.now.replaceChildren(table(["series", "samples", "why it stopped", "level of each check"],
        done.map((s) => [s.series, s.samples, stopped(s.precision), levelWords(s.precision, confidenceOf(d))]),
        { id: "precise-final" }));
      return;
    }
    if (!this.last) {
      this.status.textContent = LIVE.has(d.state)
        ? `The pilot runs ${d.samples} samples; the chart previews them until the final statistics come. `
          + "Check points follow, each adding samples to the series short of the target."
        : "No check point was seen on this page.";
      this.now.replaceChildren();
      return;
    }
    const p0 = this.last[0];
    this.status.textContent = `Check ${p0.check} of ${p0.checks}; each check's intervals hold with probability `
      + levelWords(p0, confidenceOf(d)) + ", so that all of them hold together with the asked confidence.";
    this.now.replaceChildren(table(["series", "samples so far", "worst half-width", "reached"],
      this.last.map((p) => [p.series, p.samples, worstWords(p), p.reached ? "yes" : p.budget_stopped ? "budget" : "not yet"]),
      { id: "precise-latest" }));
  }
}
