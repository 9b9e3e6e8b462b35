// anacomp serve: the page. No external assets; talks to /api/*.
"use strict";
const $ = (id) => document.getElementById(id);
const COLORS = ["#4f4", "#ff4", "#4cf", "#f8f", "#fa4", "#aaf", "#fff", "#8f8"];
let patch = null;     // GET /api/patch
let run = -1;         // run id of the traces on the scope
let trace = { t: [], v: [] };
let latched = [];
let selected = null;  // the element shown in the editor
let problems = [];    // diagnostics of the last refused edit
let frames = 0;       // frames received (the e2e test measures the rate)
let draws = 0;        // scope redraws
let drawnXY = null;   // the X–Y pair [x, y] of the last redraw, or null (the e2e test reads it)
let fps = 0;          // frames received in the last second
let lastStatus = null;
let fpsBase = 0;
let drawPending = false;
let zoom = 1;         // the diagram's scale
let graphSize = { W: 300, H: 200 };

function msg(text, bad) { $("msg").textContent = text || ""; $("msg").style.color = bad ? "#f88" : "#ffb"; }

async function api(path, body) {
  let r;
  try {
    r = await fetch(path, body === undefined ? {} : {
      method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) });
  } catch (e) {
    return { ok: false, status: 0, data: { error: "the server does not answer" } };
  }
  let data = null;
  try { data = await r.json(); } catch (e) { data = { error: "bad answer" }; }
  return { ok: r.ok, status: r.status, data };
}

const SVG = ["svg", "g", "path", "circle", "line", "text", "polygon", "marker", "defs", "rect", "title"];
function el(tag, attrs, text) {
  const e = SVG.includes(tag) ? document.createElementNS("http://www.w3.org/2000/svg", tag) : document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
  if (text !== undefined) e.textContent = text;
  return e;
}

// element data of the serde form {"Pot": {...}}
function body(id) {
  const e = patch.patch.elements[id];
  return e ? Object.values(e)[0] : {};
}
const isPot = (e) => e && e.kind === "Pot";
const fmt4 = (v) => Number(v).toFixed(4);
function signals() { return ["+REF", "-REF", ...patch.elements.map((e) => e.id)]; }

// ---------------------------------------------------------------------------
// The diagram: a layered layout. Feedback edges (found by a depth-first
// search from the elements that read no other element) are set aside; every
// other element sits right of what it reads (longest path), a pot half a
// column after its source; an element that reads only the references moves
// up next to what it feeds (an IC pot beside its integrator). Within a
// column the order follows the neighbours' mean height (barycentres), then
// heights are relaxed towards the neighbours and kept apart.

const GX = 140, GY = 62, MX = 60, MY = 46;

function layout() {
  const E = patch.elements, ids = E.map((e) => e.id), by = {};
  E.forEach((e) => (by[e.id] = e));
  const preds = {}, succs = {};
  ids.forEach((id) => { preds[id] = []; succs[id] = []; });
  for (const e of E) for (const s of e.sources) {
    if (by[s.from] && !preds[e.id].includes(s.from)) { preds[e.id].push(s.from); succs[s.from].push(e.id); }
  }
  // feedback edges by DFS
  const state = {}, back = new Set();
  const roots = ids.filter((id) => preds[id].length === 0);
  function dfs(u) {
    state[u] = 1;
    for (const v of succs[u]) {
      if (state[v] === 1) back.add(u + "\u0000" + v);
      else if (!state[v]) dfs(v);
    }
    state[u] = 2;
  }
  [...roots, ...ids].forEach((id) => { if (!state[id]) dfs(id); });
  const fwd = (u, v) => !back.has(u + "\u0000" + v);
  const w = (u, v) => (isPot(by[u]) || isPot(by[v]) ? 0.5 : 1);
  // longest path over forward edges (memoised; forward edges form a DAG)
  const col = {};
  function c(v) {
    if (col[v] !== undefined) return col[v];
    col[v] = 0;
    let m = 0;
    for (const u of preds[v]) if (fwd(u, v)) m = Math.max(m, c(u) + w(u, v));
    return (col[v] = m);
  }
  ids.forEach(c);
  for (const r of roots) {
    const next = succs[r].map((v) => col[v] - w(r, v));
    if (next.length) col[r] = Math.max(0, Math.min(...next));
  }
  // columns, first in file order, then by barycentres
  const keys = [...new Set(ids.map((id) => col[id]))].sort((a, b) => a - b);
  const cols = keys.map((k) => ids.filter((id) => col[id] === k));
  const rank = {};
  const setRanks = () => cols.forEach((cl) => cl.forEach((id, i) => (rank[id] = i)));
  setRanks();
  const bary = (id, ns) => (ns.length ? ns.reduce((a, n) => a + rank[n], 0) / ns.length : rank[id]);
  for (let sweep = 0; sweep < 6; sweep++) {
    const order = sweep % 2 ? [...cols.keys()].reverse() : [...cols.keys()];
    for (const k of order) {
      const b = {};
      for (const id of cols[k]) b[id] = bary(id, sweep % 2 ? succs[id] : preds[id].concat(succs[id].filter((s) => col[s] < col[id])));
      cols[k].sort((p, q) => b[p] - b[q]);
      cols[k].forEach((id, i) => (rank[id] = i));
    }
  }
  // heights: start stacked, relax towards neighbours, keep GY apart
  const y = {};
  cols.forEach((cl) => cl.forEach((id, i) => (y[id] = i * GY)));
  for (let it = 0; it < 8; it++) {
    for (const cl of cols) {
      for (const id of cl) {
        const ns = preds[id].concat(succs[id]);
        if (ns.length) y[id] = 0.5 * y[id] + 0.5 * (ns.reduce((a, n) => a + y[n], 0) / ns.length);
      }
      for (let i = 1; i < cl.length; i++) y[cl[i]] = Math.max(y[cl[i]], y[cl[i - 1]] + GY);
    }
  }
  const top = Math.min(...ids.map((id) => y[id]));
  const pos = {};
  for (const id of ids) pos[id] = { x: MX + col[id] * GX, y: MY + y[id] - top };
  return { pos, back, by };
}

// where a wire enters element `e` for its source field `field`
function port(e, field, p) {
  const n = e.sources.filter((s) => s.field.startsWith("inputs")).length;
  const m = /^inputs\[(\d+)\]$/.exec(field);
  if (m) return { x: p.x - 20, y: p.y + (Number(m[1]) - (n - 1) / 2) * Math.min(9, 28 / Math.max(n, 1)) };
  if (field === "ic") return { x: p.x - 4, y: p.y - 17 };
  if (field === "hi" || field === "y" || field === "den") return { x: p.x - 20, y: p.y + 7 };
  if (field === "lo" || field === "x" || field === "num") return { x: p.x - 20, y: p.y - 7 };
  return { x: p.x - 20, y: p.y };
}

const SYMBOL = { Multiplier: "×", Divider: "÷", Root: "√", Comparator: "CMP", Dfg: "f(x)", Limiter: "LIM", DeadZone: "DZ", Gain: "k" };

function drawGraph() {
  const svg = $("graph");
  svg.innerHTML = "";
  const defs = el("defs");
  for (const [id, color] of [["arrow", "#779"], ["arrowb", "#b85"]]) {
    const mk = el("marker", { id, viewBox: "0 0 10 10", refX: "10", refY: "5", markerWidth: "5", markerHeight: "5", orient: "auto" });
    mk.appendChild(el("path", { d: "M0,0 L10,5 L0,10 z", fill: color }));
    defs.appendChild(mk);
  }
  svg.appendChild(defs);
  const { pos, back, by } = layout();
  const bad = new Map();
  for (const d of problems) if (d.element && !bad.has(d.element)) bad.set(d.element, d.message);
  let W = 0, H = 0;
  for (const p of Object.values(pos)) { W = Math.max(W, p.x + 90); H = Math.max(H, p.y + 60); }
  const wires = el("g");
  for (const e of patch.elements) {
    const b = pos[e.id];
    const data = body(e.id);
    for (const s of e.sources) {
      const a = pos[s.from];
      const q = port(e, s.field, b);
      let d, cls = "edge";
      if (!a && s.field === "ic") {
        // the machine's references: a short stub with its name (from
        // above into an IC)
        wires.appendChild(el("text", { class: "ref", x: q.x - 30, y: q.y - 12 }, s.from));
        d = `M${q.x},${q.y - 12} L${q.x},${q.y}`;
      } else if (!a) {
        wires.appendChild(el("text", { class: "ref", x: q.x - 34, y: q.y + 3 }, s.from));
        d = `M${q.x - 12},${q.y} L${q.x},${q.y}`;
      } else if (back.has(s.from + "\u0000" + e.id) || a.x >= q.x) {
        const sx = a.x + 18, dx = Math.abs(q.x - sx);
        const dip = Math.min(60 + 0.15 * dx, 160) + 0.3 * Math.abs(a.y - q.y);
        const low = Math.max(a.y, q.y) + dip;
        d = `M${sx},${a.y} C${sx + 50},${a.y} ${sx + 50},${low} ${sx},${low} L${q.x - 30},${low} C${q.x - 70},${low} ${q.x - 50},${q.y} ${q.x},${q.y}`;
        cls = "edge back";
        H = Math.max(H, low + 10);
      } else {
        const sx = a.x + (isPot(by[s.from]) ? 16 : 18), mid = (sx + q.x) / 2;
        d = `M${sx},${a.y} C${mid},${a.y} ${mid},${q.y} ${q.x},${q.y}`;
      }
      wires.appendChild(el("path", { class: cls, d }));
      const m = /^inputs\[(\d+)\]$/.exec(s.field);
      const g = m && data.inputs ? data.inputs[Number(m[1])].gain : 1;
      if (g !== undefined && g !== 1) wires.appendChild(el("text", { class: "gain", x: q.x - 16, y: q.y - 2 }, String(g)));
      if (s.field === "ic") wires.appendChild(el("text", { class: "gain", x: q.x + 3, y: q.y - 3 }, "IC"));
    }
  }
  svg.appendChild(wires);
  for (const e of patch.elements) {
    const p = pos[e.id];
    const g = el("g", { transform: `translate(${p.x},${p.y})`, "data-id": e.id, class: "node" });
    if (bad.has(e.id)) g.classList.add("bad");
    if (selected === e.id) g.classList.add("sel");
    const data = body(e.id);
    if (e.kind === "Pot") {
      g.appendChild(el("circle", { class: "el", r: 16 }));
      g.appendChild(el("line", { x1: 9, y1: 9, x2: 15, y2: 15, stroke: "#333" }));
      g.appendChild(el("text", { class: "val", x: 0, y: 4 }, fmt4(data.setting).replace(/^0/, "")));
    } else if (["Integrator", "Summer", "Inverter", "HighGain"].includes(e.kind)) {
      g.appendChild(el("polygon", { class: "el", points: "-18,-17 -18,17 18,0" }));
      if (e.kind === "Integrator") {
        // the capacitor mark: a box on the input side, two plates inside
        g.appendChild(el("rect", { class: "el", x: -30, y: -17, width: 12, height: 34 }));
        g.appendChild(el("line", { x1: -26, y1: -8, x2: -26, y2: 8, stroke: "#333", "stroke-width": 2 }));
        g.appendChild(el("line", { x1: -22, y1: -8, x2: -22, y2: 8, stroke: "#333", "stroke-width": 2 }));
      }
      if (e.kind === "HighGain") g.appendChild(el("text", { class: "val", x: -6, y: 4 }, "∞"));
      if (e.kind === "Summer") g.appendChild(el("text", { class: "val", x: -6, y: 4 }, "Σ"));
    } else {
      const label = e.kind === "Function" ? String(data.function || "f") : SYMBOL[e.kind] || e.kind;
      g.appendChild(el("rect", { class: "el", x: -20, y: -15, width: 40, height: 30, rx: 3 }));
      g.appendChild(el("text", { class: "val", x: 0, y: 4 }, label));
    }
    const lamp = patch.amplifiers.indexOf(e.id);
    if (lamp >= 0) g.appendChild(el("circle", { class: "glamp", id: "glamp-" + lamp, cx: 14, cy: -16, r: 4 }));
    g.appendChild(el("text", { class: "id", x: 0, y: 30 }, e.id));
    if (bad.has(e.id)) {
      const m = bad.get(e.id);
      g.appendChild(el("text", { class: "errtext", x: -24, y: 42 }, m.length > 48 ? m.slice(0, 47) + "…" : m));
    }
    g.appendChild(el("title", {}, `${e.id}: ${e.kind}${data.note ? " — " + data.note : ""}`));
    g.addEventListener("click", () => select(e.id));
    svg.appendChild(g);
  }
  W = Math.max(W, 300); H = Math.max(H, 200);
  graphSize = { W, H };
  svg.setAttribute("width", W * zoom);
  svg.setAttribute("height", H * zoom);
  svg.setAttribute("viewBox", `0 0 ${W} ${H}`);
}

// the diagram's zoom: 1 is its natural size; "fit" shows it whole
function setZoom(z) {
  zoom = Math.min(2, Math.max(0.1, z));
  const svg = $("graph");
  svg.setAttribute("width", graphSize.W * zoom);
  svg.setAttribute("height", graphSize.H * zoom);
}

// ---------------------------------------------------------------------------
// The element editor: ICs, gains, wires, pot settings.

function field(label, name, input) {
  const row = el("div", { class: "field", "data-field": name });
  row.appendChild(el("label", {}, label));
  row.appendChild(input);
  row.appendChild(el("span", { class: "err" }));
  return row;
}

function numberInput(value, onchange, step) {
  const i = el("input", { type: "number", step: step || "any", value: String(value) });
  i.addEventListener("change", () => onchange(Number(i.value)));
  return i;
}

function signalSelect(value, withNone) {
  const s = el("select");
  if (withNone) s.appendChild(el("option", { value: "None" }, "(none)"));
  for (const id of signals()) s.appendChild(el("option", { value: id }, id));
  s.value = value === null || value === undefined ? "None" : value;
  return s;
}

function select(id) {
  selected = id;
  drawGraph();
  drawEditor();
}

function drawEditor() {
  const box = $("editor");
  box.innerHTML = "";
  const e = selected && patch.elements.find((x) => x.id === selected);
  if (!e) { box.appendChild(el("p", { class: "hint" }, "Click an element of the diagram to edit it.")); return; }
  const data = body(e.id);
  box.appendChild(el("h3", {}, `${e.id} · ${e.kind}`));
  if (data.note) box.appendChild(el("p", { class: "note" }, data.note));
  box.appendChild(field("", "", el("span")));
  if (e.kind === "Pot") {
    box.appendChild(field("setting", "setting", numberInput(fmt4(data.setting), (v) => setField(e.id, "setting", v), "0.0001")));
  }
  if (e.kind === "Gain") box.appendChild(field("gain", "gain", numberInput(data.gain, (v) => setField(e.id, "gain", v))));
  if (e.kind === "Integrator") {
    const s = signalSelect(data.ic, true);
    s.addEventListener("change", () => setField(e.id, "ic", s.value));
    box.appendChild(field("IC from", "ic", s));
  }
  if (Array.isArray(data.inputs)) {
    data.inputs.forEach((inp, i) => {
      const wrap = el("span");
      wrap.appendChild(el("code", {}, inp.from + " × "));
      wrap.appendChild(numberInput(inp.gain, (v) => setField(e.id, `inputs[${i}].gain`, v)));
      const b = el("button", { class: "small", title: "disconnect this input" }, "disconnect");
      b.addEventListener("click", () => edit({ op: "disconnect", id: e.id, from: inp.from }));
      wrap.appendChild(b);
      box.appendChild(field(`input ${i}`, `inputs[${i}].gain`, wrap));
    });
    const wrap = el("span");
    const from = signalSelect(e.id, false);
    const gain = el("input", { type: "number", step: "any", value: "1", class: "gain-new" });
    const b = el("button", { class: "small" }, "connect");
    b.addEventListener("click", () => edit({ op: "connect", id: e.id, from: from.value, gain: Number(gain.value) }));
    wrap.appendChild(from); wrap.appendChild(el("span", {}, " × ")); wrap.appendChild(gain); wrap.appendChild(b);
    box.appendChild(field("new input", "inputs", wrap));
  }
  // the other sources (a comparator's contacts, a multiplier's operands...)
  for (const s of e.sources) {
    if (!s.field.startsWith("inputs") && s.field !== "ic") box.appendChild(field(s.field, s.field, el("code", {}, s.from)));
  }
  showProblems();
}

// ---------------------------------------------------------------------------
// The pots: a field with 4 decimals and a slider, as on the machine.

function drawPots() {
  const t = $("pots");
  t.innerHTML = "";
  for (const e of patch.elements) {
    if (e.kind !== "Pot") continue;
    const v = Number(body(e.id).setting);
    const tr = el("tr", { id: "pot-" + e.id });
    tr.appendChild(el("td", {}, e.id));
    const td = el("td");
    const inp = el("input", { class: "pot", type: "number", step: "0.0001", min: "0", max: "1", value: fmt4(v) });
    const knob = el("input", { class: "knob", type: "range", min: "0", max: "1", step: "0.0001", value: String(v) });
    inp.addEventListener("change", () => setField(e.id, "setting", Number(inp.value)));
    knob.addEventListener("input", () => (inp.value = fmt4(knob.value)));
    knob.addEventListener("change", () => setField(e.id, "setting", Number(fmt4(knob.value))));
    td.appendChild(inp);
    td.appendChild(knob);
    tr.appendChild(td);
    tr.appendChild(el("td", { class: "err" }));
    t.appendChild(tr);
  }
}

function drawLamps() {
  const d = $("lamps");
  d.innerHTML = "";
  latched = patch.amplifiers.map(() => false);
  patch.amplifiers.forEach((a, i) => d.appendChild(el("span", { class: "lamp", id: "lamp-" + i }, a)));
  if (!patch.scaled) d.appendChild(el("span", {}, " (unscaled patch: no machine limits)"));
}

function lamps(on) {
  on.forEach((lit, i) => {
    latched[i] = latched[i] || lit;
    const cls = lit ? " lit" : latched[i] ? " was" : "";
    const l = $("lamp-" + i);
    if (l) l.className = "lamp" + cls;
    const g = $("glamp-" + i);
    if (g) g.setAttribute("class", "glamp" + cls);
  });
}

// ---------------------------------------------------------------------------
// Edits

function clearProblems() {
  problems = [];
  document.querySelectorAll(".err").forEach((e) => (e.textContent = ""));
  document.querySelectorAll(".field.bad, tr.badpot").forEach((e) => e.classList.remove("bad", "badpot"));
}

// a diagnostic as shown beside its field: the message and where in the file
const where = (d) => d.message + (d.line ? ` (line ${d.line}, col ${d.col})` : "");

// the diagnostics at their element: the pot's row, the editor's field
function showProblems() {
  for (const d of problems) {
    const id = d.element || "";
    const cell = document.querySelector(`#pot-${CSS.escape(id)} .err`);
    if (cell && (d.field === "setting" || !d.field)) {
      cell.textContent = where(d);
      cell.title = d.text;
      cell.parentElement.classList.add("badpot");
    }
    if (id === selected) {
      const f = document.querySelector(`#editor [data-field="${CSS.escape(d.field || "")}"]`) ||
        document.querySelector(`#editor [data-field=""]`);
      if (f) {
        f.classList.add("bad");
        f.querySelector(".err").textContent = where(d);
        f.title = d.text;
      }
    }
  }
}

async function edit(e) {
  const r = await api("/api/set", e);
  clearProblems();
  if (r.ok) {
    msg(r.data.dirty ? "changed (not saved)" : "");
    await loadPatch();
  } else {
    problems = r.data.diagnostics || [];
    // a refused edit of another element than the one shown: show that one
    const first = problems.find((d) => d.element);
    if (first && first.element !== selected && patch.elements.some((x) => x.id === first.element)) selected = first.element;
    drawGraph();
    drawEditor();
    drawPots();
    showProblems();
    msg(r.data.error, true);
  }
}

function setField(id, field, value) { return edit({ id, field, value }); }

async function loadPatch() {
  const r = await api("/api/patch");
  if (!r.ok) return msg(r.data.error, true);
  patch = r.data;
  $("title").textContent = patch.patch.title || "anacomp";
  $("file").textContent = (patch.file || "(built-in patch)") + (patch.dirty ? " *" : "");
  $("save").disabled = !patch.saveable;
  $("volts-label").style.display = patch.scaled ? "" : "none";
  if (selected && !patch.elements.some((e) => e.id === selected)) selected = null;
  drawGraph();
  drawEditor();
  drawPots();
  drawLamps();
  drawLegend();
  drawScaling();
  loadStatic();
  draw();
}

async function loadStatic() {
  const r = await api("/api/static");
  const t = $("static");
  t.innerHTML = "<tr><th>element</th><th>kind</th><th>output</th><th>derivative</th></tr>";
  if (!r.ok) return msg(r.data.error, true);
  for (const row of r.data) {
    const tr = el("tr", { class: row.overloaded ? "bad" : "" });
    tr.appendChild(el("td", {}, row.element));
    tr.appendChild(el("td", {}, row.kind));
    tr.appendChild(el("td", {}, row.output.toFixed(4)));
    tr.appendChild(el("td", {}, row.derivative === null ? "" : row.derivative.toFixed(4)));
    t.appendChild(tr);
  }
}

// ---------------------------------------------------------------------------
// The scaling report: what a scaled patch carries.

async function drawScaling() {
  const d = $("scaling");
  d.innerHTML = "";
  // the full report, when the server was given the sheet
  const r = await api("/api/scaling");
  d.innerHTML = "";
  if (r.ok) {
    d.appendChild(el("p", {}, `Scaled by the sheet ${r.data.sheet}: ${r.data.summary}`));
    if (!r.data.matches) d.appendChild(el("p", { class: "err" }, "The patch was edited since: the report is of the sheet's scaling, not of the patch as it is now."));
    const det = el("details", { id: "explain" });
    det.appendChild(el("summary", {}, `anacomp explain ${r.data.sheet}: every rule, element by element`));
    det.appendChild(el("pre", {}, r.data.explain));
    d.appendChild(det);
  } else if (patch.scaled) {
    d.appendChild(el("p", { class: "hint" }, "What the patch carries is below; the scaler's report of every rule comes with the sheet: anacomp serve PATCH --sheet SHEET."));
  }
  if (!patch.scaled) {
    d.appendChild(el("p", {}, "Unscaled patch: signals are problem variables, no machine limits apply."));
    return;
  }
  const ref = patch.reference, bt = patch.time_scale;
  d.appendChild(el("p", {}, `Machine unit ${ref} V; time scale βt = ${bt} computer seconds per problem second` +
    (bt === 1 ? " (no time scaling)." : `: ${bt > 1 ? "slowed down" : "sped up"} ${bt > 1 ? bt : 1 / bt}×.`)));
  const t = el("table");
  t.innerHTML = "<tr><th>trace</th><th>signal</th><th>unit</th><th>per volt</th><th>full scale</th></tr>";
  for (const tr of patch.traces) {
    const sig = (patch.patch.record.find((r) => r.label === tr.label) || {}).signal || "";
    const row = el("tr");
    for (const c of [tr.label, sig, tr.unit, String(+tr.factor.toPrecision(6)), `±${+(Math.abs(tr.factor) * ref).toPrecision(6)} ${tr.unit}`]) row.appendChild(el("td", {}, c));
    t.appendChild(row);
  }
  d.appendChild(t);
  const notes = el("table", { class: "notes" });
  notes.innerHTML = "<tr><th>element</th><th>what the scaling made of it</th></tr>";
  for (const e of patch.elements) {
    const data = body(e.id);
    const lines = [];
    if (data.note) lines.push(data.note);
    for (const inp of data.inputs || []) if (inp.note) lines.push(`${inp.from} × ${inp.gain}: ${inp.note}`);
    if (!lines.length) continue;
    const row = el("tr");
    row.appendChild(el("td", {}, e.id));
    row.appendChild(el("td", {}, lines.join(" · ")));
    notes.appendChild(row);
  }
  d.appendChild(notes);
}

// ---------------------------------------------------------------------------
// The scope: problem units on problem time for a scaled patch (each trace
// full scale at ± its factor × reference, as `anacomp run` converts), or
// volts on computer time; X–Y pairs alike.

function problemUnits() { return patch && patch.scaled && !$("volts").checked; }

function drawLegend() {
  const lg = $("legend");
  lg.innerHTML = "";
  patch.traces.forEach((t, i) => {
    const pu = problemUnits();
    const fs = Math.abs(t.factor) * patch.reference;
    const per = patch.scaled ? (pu ? `${+(fs / 4).toPrecision(3)} ${t.unit}/div` : `${patch.reference / 4} V/div`) : `[${t.unit}]`;
    const s = el("span", {}, `■ ${t.label} ${per}`);
    s.style.color = COLORS[i % COLORS.length];
    lg.appendChild(s);
  });
}

function onFrame(f) {
  frames++;
  if (f.run !== run) { run = f.run; trace = { t: [], v: f.values.map(() => []) }; latched = latched.map(() => false); }
  for (const x of f.t) trace.t.push(x);
  f.values.forEach((c, i) => { if (trace.v[i]) for (const x of c) trace.v[i].push(x); });
  lamps(f.lamps);
  if (!drawPending) { drawPending = true; requestAnimationFrame(() => { drawPending = false; draw(); }); }
}

function ticks(lo, hi, n) {
  const step0 = (hi - lo) / n, mag = Math.pow(10, Math.floor(Math.log10(step0)));
  const step = [1, 2, 2.5, 5, 10].map((m) => m * mag).find((s) => s >= step0) || step0;
  const out = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) out.push(Math.abs(v) < step * 1e-9 ? 0 : v);
  return out;
}
const num = (v) => String(+v.toPrecision(4));

function draw() {
  draws++;
  const c = $("scope"), g = c.getContext("2d");
  const L = 64, R = 12, T = 10, B = 28, w = c.width - L - R, h = c.height - T - B;
  g.fillStyle = "#031"; g.fillRect(0, 0, c.width, c.height);
  if (!patch) return;
  const pu = problemUnits();
  const ref = patch.reference;
  const xy = $("xy").checked && patch.xy.length > 0;
  drawnXY = xy ? patch.xy[0] : null;
  // each trace in screen units: ±1 is full scale on a scaled patch
  const tr = patch.traces;
  let norm, lo = -1, hi = 1;
  if (patch.scaled) {
    norm = (i, v) => (pu ? (v * Math.sign(tr[i].factor || 1)) / ref : v / ref);
  } else {
    lo = Infinity; hi = -Infinity;
    trace.v.forEach((col, i) => { for (const v of col) { const p = v * tr[i].factor; if (p < lo) lo = p; if (p > hi) hi = p; } });
    if (!(hi > lo)) { lo -= 1; hi += 1; }
    const pad = 0.05 * (hi - lo); lo -= pad; hi += pad;
    norm = (i, v) => v * tr[i].factor;
  }
  const T0 = patch.duration || 1, ts = pu || !patch.scaled ? patch.time_scale || 1 : 1;
  const sx = (t) => L + (t / T0) * w, sy = (u) => T + h - ((u - lo) / (hi - lo)) * h;
  const sxu = (u) => L + ((u - lo) / (hi - lo)) * w;
  g.font = "11px monospace"; g.lineWidth = 1;
  // the graticule and its labels
  g.strokeStyle = "#154"; g.fillStyle = "#8b9";
  const grid = (x1, y1, x2, y2) => { g.beginPath(); g.moveTo(x1, y1); g.lineTo(x2, y2); g.stroke(); };
  const unitOf = (i) => (patch.scaled && !pu ? "V" : tr[i] ? tr[i].unit : "");
  const label = (i, u) => (patch.scaled ? (pu ? u * Math.abs(tr[i].factor) * ref : u * ref) : u);
  const yIdx = xy ? patch.xy[0][1] : 0, xIdx = xy ? patch.xy[0][0] : -1;
  const yt = patch.scaled ? [-1, -0.75, -0.5, -0.25, 0, 0.25, 0.5, 0.75, 1] : ticks(lo, hi, 6);
  for (const u of yt) {
    grid(L, sy(u), L + w, sy(u));
    if (tr[yIdx]) g.fillText(num(label(yIdx, u)), 2, sy(u) + 4);
  }
  if (tr[yIdx]) { g.fillStyle = COLORS[yIdx % COLORS.length]; g.fillText(`${tr[yIdx].label} [${unitOf(yIdx)}]`, L + 4, T + 12); g.fillStyle = "#8b9"; }
  if (xy) {
    for (const u of yt) { grid(sxu(u), T, sxu(u), T + h); g.fillText(num(label(xIdx, u)), sxu(u) - 12, T + h + 14); }
    g.fillText(`${tr[xIdx].label} [${unitOf(xIdx)}]`, L + w - 90, T + h + 26);
  } else {
    for (const t of ticks(0, T0 / ts, 10)) { grid(sx(t * ts), T, sx(t * ts), T + h); g.fillText(num(t), sx(t * ts) - 8, T + h + 14); }
    g.fillText(pu || !patch.scaled ? "t [s]" : "t [s, computer]", L + w - 110, T + h + 26);
  }
  g.strokeStyle = "#6a8"; g.strokeRect(L, T, w, h);
  g.save(); g.beginPath(); g.rect(L, T, w, h); g.clip();
  g.lineWidth = 1.5;
  const series = xy ? patch.xy.map(([a, b]) => [a, b]) : trace.v.map((_, i) => [-1, i]);
  series.forEach(([a, b], k) => {
    const ys = trace.v[b], xs = a >= 0 ? trace.v[a] : trace.t;
    if (!xs || !ys) return;
    g.strokeStyle = COLORS[(xy ? k : b) % COLORS.length]; g.beginPath();
    for (let j = 0; j < ys.length; j++) {
      const X = a >= 0 ? sxu(norm(a, xs[j])) : sx(xs[j]), Y = sy(norm(b, ys[j]));
      j ? g.lineTo(X, Y) : g.moveTo(X, Y);
    }
    g.stroke();
  });
  g.restore();
}

function onStatus(s) {
  lastStatus = s;
  document.querySelectorAll("[data-mode]").forEach((b) => b.classList.toggle("on", b.dataset.mode === s.mode));
  $("rep").checked = s.repetitive;
  if (document.activeElement !== $("speed")) $("speed").value = s.speed;
  const ts = patch && patch.time_scale ? patch.time_scale : 1;
  $("status").textContent = `${s.mode.toUpperCase()}${s.done ? " (end of run)" : ""} · run ${s.run}` +
    ` · t = ${((trace.t.length ? trace.t[trace.t.length - 1] : s.t) / ts).toFixed(2)} s` + ` · ${fps} frames/s` +
    ` · worst lateness ${(s.worst_late * 1e3).toFixed(1)} ms` + (s.error ? ` · ${s.error}` : "");
}

// ---------------------------------------------------------------------------
// Save, and the way out of a conflict with the file on disk.

async function reload(keep) {
  const r = await api("/api/reload", { keep_edits: keep });
  if (!r.ok) {
    problems = r.data.diagnostics || [];
    showProblems();
    return msg(r.data.error, true);
  }
  $("conflict").hidden = true;
  clearProblems();
  msg(keep ? "reloaded from disk, edits kept (not saved)" : "reloaded from disk");
  await loadPatch();
}

document.querySelectorAll("[data-mode]").forEach((b) => b.addEventListener("click", () => api("/api/control", { mode: b.dataset.mode })));
$("rep").addEventListener("change", () => api("/api/control", { repetitive: $("rep").checked }));
$("speed").addEventListener("change", async () => {
  const r = await api("/api/control", { speed: Number($("speed").value) });
  if (!r.ok) msg(r.data.error, true);
});
$("xy").addEventListener("change", draw);
$("volts").addEventListener("change", () => { drawLegend(); draw(); });
$("refresh-static").addEventListener("click", loadStatic);
$("save").addEventListener("click", async () => {
  const r = await api("/api/save", {});
  msg(r.ok ? "saved" : r.data.error, !r.ok);
  $("conflict").hidden = r.ok || r.status !== 409 || !patch.saveable;
  if (r.ok) loadPatch();
});
$("reload-discard").addEventListener("click", () => reload(false));
$("zoom-in").addEventListener("click", () => setZoom(zoom * 1.25));
$("zoom-out").addEventListener("click", () => setZoom(zoom / 1.25));
$("zoom-fit").addEventListener("click", () => setZoom(Math.min(1, ($("graphbox").clientWidth - 4) / graphSize.W)));
$("reload-keep").addEventListener("click", () => reload(true));
// the frame rate over the last second, and the status line's time
setInterval(() => { fps = frames - fpsBase; fpsBase = frames; }, 1000);
setInterval(() => { if (lastStatus) onStatus(lastStatus); }, 250);

const es = new EventSource("/api/events");
es.addEventListener("frame", (e) => onFrame(JSON.parse(e.data)));
es.addEventListener("status", (e) => onStatus(JSON.parse(e.data)));
es.onerror = () => msg("connection to the server lost; retrying", true);
es.onopen = () => msg("");
loadPatch();
