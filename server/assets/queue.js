// The queue page: every study the caller may see, newest first, with
// filters, cancel and delete, and the choice of studies to compare.
"use strict";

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
  saidBefore();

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
