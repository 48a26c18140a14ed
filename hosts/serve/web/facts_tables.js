// Each model's facts as a table: the live ones (the last delta's marked) or those of the past
// moment shown, filtered by the page's filter.
import { $, keyOf, state } from "./viewer_state.js";

export function shownModels() {
  if (state.past !== null && state.pastFacts) return state.pastFacts;
  return new Map([...state.models].map(([m, facts]) => [m, [...facts.values()]]));
}
function measurementText(m) {
  return Object.entries(m ?? {})
    .map(([k, v]) => `${k}=${Array.isArray(v) ? `[${v.join(",")}]` : typeof v === "number" ? +v.toFixed(3) : v}`)
    .join(" ");
}
export function renderTables(afterRender = () => {}) {
  const filter = $("filter").value.trim().toLowerCase();
  const root = $("tables");
  root.replaceChildren();
  for (const [model, facts] of [...shownModels()].sort(([a], [b]) => a.localeCompare(b))) {
    const h = document.createElement("h2");
    h.textContent = `${model}'s model${state.past !== null ? ` at t = ${state.past}` : ""}`;
    const table = document.createElement("table");
    table.dataset.model = model;
    table.innerHTML = "<thead><tr><th>subject</th><th>predicate</th><th>object</th><th>measurement</th><th>since</th><th>source</th></tr></thead>";
    const body = document.createElement("tbody");
    const sorted = [...facts].sort((a, b) => keyOf(a).localeCompare(keyOf(b)));
    for (const f of sorted) {
      const text = `${f.subject} ${f.predicate} ${f.object}`.toLowerCase();
      if (filter && !text.includes(filter)) continue;
      const tr = document.createElement("tr");
      tr.dataset.fact = `${f.subject} ${f.predicate} ${f.object}`;
      if (state.past === null && state.changed.has(keyOf(f))) tr.className = "changed";
      if (state.past !== null) tr.className = "past";
      const source = f.inferred ? `rule ${f.rule}` : f.relation;
      for (const [cls, v] of [["", f.subject], ["", f.predicate], ["", f.object], ["m", measurementText(f.measurement)], ["", Number(f.since).toFixed(2)], ["", source]]) {
        const td = document.createElement("td");
        if (cls) td.className = cls;
        td.textContent = v;
        tr.append(td);
      }
      body.append(tr);
    }
    table.append(body);
    root.append(h, table);
  }
  afterRender();
}
