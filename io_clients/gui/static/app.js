// The rtcosim operator page: system list, run control, signal browser, plots, diagram,
// statistics and events, fed by the server's WebSocket (/ws/NAME) and JSON API (/api/...).
"use strict";

const $ = sel => document.querySelector(sel);
const gui = window.gui = {
  system: null, catalog: null, index: {}, snap: null, ws: null, stats: null, events: [],
  plot: null, xy: null, frames: 0, frameTimes: [],
  // this page's id: the server ends the recordings it started when its tab is closed
  client: (crypto.randomUUID ? crypto.randomUUID() : String(Math.random()).slice(2) + String(Date.now())),
  // the other views' hooks (recordings.js, driver.js, topview.js): open(catalog), snap(msg), frame(ts), view(name)
  hooks: { open: [], snap: [], frame: [], view: [] },
};
function runHooks(kind, arg) {
  for (const f of gui.hooks[kind]) {
    try { f(arg); } catch (e) { say(`page error in the ${kind} handler: ${e.message}`, "error"); }
  }
}
// a message to the server over the live connection (false: not connected)
gui.send = msg => {
  if (!gui.ws || gui.ws.readyState !== WebSocket.OPEN) return false;
  gui.ws.send(JSON.stringify(msg)); return true;
};

function fmt(v) {
  if (v === null || v === undefined) return "-";
  if (typeof v === "boolean") return v ? "true" : "false";
  if (typeof v === "number") return Number.isInteger(v) ? String(v) : String(Number(v.toPrecision(7)));
  return String(v);
}
function num(v) { return typeof v === "boolean" ? (v ? 1 : 0) : (typeof v === "number" ? v : null); }
function el(tag, attrs = {}, ...kids) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === "class") e.className = v; else if (k === "text") e.textContent = v;
    else if (k.startsWith("on")) e.addEventListener(k.slice(2), v); else e.setAttribute(k, v);
  }
  for (const k of kids) e.append(k);
  return e;
}

// ---- messages: one line, never a stack trace --------------------------------------------
let messageTimer = null;
function say(text, kind = "ok") {
  const m = $("#message");
  m.textContent = text; m.className = kind;
  clearTimeout(messageTimer);
  if (kind === "ok") messageTimer = setTimeout(() => { m.textContent = ""; m.className = ""; }, 4000);
}

async function api(path, body) {
  let resp;
  try {
    resp = await fetch(path, body === undefined ? {} : {
      method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) });
  } catch (e) {
    say("the rtcosim gui server does not answer (is it still running?)", "error");
    return null;
  }
  let data = null;
  try { data = await resp.json(); } catch (e) { data = null; }
  if (!resp.ok) {
    say((data && data.error) || `request failed (HTTP ${resp.status})`, "error");
    return null;
  }
  return data;
}

// ---- systems ---------------------------------------------------------------------------------
async function refreshSystems(prefer) {
  const data = await api("/api/systems");
  if (!data) return;
  const sel = $("#system-select");
  const want = prefer || gui.system || new URLSearchParams(location.search).get("system") || data.default;
  sel.innerHTML = "";
  if (!data.systems.length) sel.append(el("option", { value: "", text: "(none running)" }));
  for (const name of data.systems) sel.append(el("option", { value: name, text: name }));
  $("#start-box").hidden = !data.can_start;
  const files = $("#start-file"); files.innerHTML = "";
  for (const f of data.files) files.append(el("option", { value: f, text: f }));
  if (gui.system && !data.systems.includes(gui.system)) gui.system = null;  // its run has ended
  const pick = data.systems.includes(want) ? want : data.systems[0];
  if (pick) { sel.value = pick; if (pick !== gui.system) await openSystem(pick); }
}

async function openSystem(name) {
  if (gui.ws) { gui.ws.onclose = null; gui.ws.close(); gui.ws = null; }
  gui.system = name; gui.snap = null;
  const cat = await api(`/api/systems/${encodeURIComponent(name)}`);
  if (!cat) return;
  gui.catalog = cat;
  gui.index = {};
  cat.signals.forEach((s, i) => { gui.index[s.name] = i; });
  buildSignalTable(); buildDiagram();
  gui.plot.clear(); gui.xy.set(null, null); renderLegend();
  const dl = $("#signal-names"); dl.innerHTML = "";
  for (const s of cat.signals) dl.append(el("option", { value: s.name }));
  runHooks("open", cat);
  connect(name);
}

function connect(name) {
  const proto = location.protocol === "https:" ? "wss" : "ws";
  const ws = new WebSocket(`${proto}://${location.host}/ws/${encodeURIComponent(name)}?client=${encodeURIComponent(gui.client)}`);
  gui.ws = ws;
  ws.onmessage = ev => {
    if (gui.ws !== ws) return;  // a frame of the system shown before
    const msg = JSON.parse(ev.data);
    if (msg.type === "snap") onSnap(msg);
    else if (msg.type === "stats") onStats(msg);
    else if (msg.type === "events") onEvents(msg.events);
    else if (msg.type === "error") say(msg.source === "write" ? `driver station: ${msg.error}` : msg.error, "error");
    else if (msg.type === "gone") { setState("gone"); say(msg.error, "error"); }
  };
  ws.onclose = ev => {
    if (gui.ws !== ws) return;
    if (ev.code === 1008) say(`the server refused the live connection: ${ev.reason}`, "error");
    setTimeout(() => { if (gui.ws === ws) refreshSystems(); }, 1500);
  };
}

function value(name) {
  const i = gui.index[name];
  return i === undefined || !gui.snap ? null : gui.snap.values[i];
}
function forced(name) { const i = gui.index[name]; return gui.snap ? gui.snap.forcedSet.has(i) : false; }

function setState(state) { const b = $("#state"); b.textContent = state; b.className = "badge " + state; }

function onSnap(msg) {
  const prev = gui.snap;
  msg.forcedSet = new Set(msg.forced);
  gui.snap = msg;
  setState(msg.state);
  $("#tick").textContent = msg.tick; $("#time").textContent = fmt(msg.time);
  $("#rt-info").textContent = msg.realtime ? (msg.rtf > 0 ? `real time x${fmt(msg.rtf)}` : "as fast as possible")
                                           : (msg.rtf > 0 ? `paced x${fmt(msg.rtf)}` : "as fast as possible");
  if (!prev || prev.tick !== msg.tick) {
    const v = n => num(value(n));
    gui.plot.push(msg.time, v);
    gui.xy.push(v);
    gui.frames++;
  }
  updateSignalValues(); updateDiagramValues(); updateLegend();
  runHooks("snap", msg);
}

// ---- run control ---------------------------------------------------------------------------------
async function control(command, extra = {}) {
  if (!gui.system) { say("no system is selected", "error"); return; }
  const r = await api(`/api/systems/${encodeURIComponent(gui.system)}/control`, { command, ...extra });
  if (r) say(r.message);
}

// ---- signal browser -----------------------------------------------------------------------------
function buildSignalTable() {
  const cat = gui.catalog, tbody = $("#signals tbody");
  tbody.innerHTML = "";
  const comps = [...new Set(cat.signals.map(s => s.owner))].sort();
  const cs = $("#filter-component"); cs.innerHTML = ""; cs.append(el("option", { value: "", text: "all components" }));
  for (const c of comps) cs.append(el("option", { value: c, text: c || "(system)" }));
  const cz = $("#filter-causality"); cz.innerHTML = ""; cz.append(el("option", { value: "", text: "all causalities" }));
  for (const c of [...new Set(cat.signals.map(s => s.causality))].sort()) cz.append(el("option", { value: c, text: c }));
  gui.rows = cat.signals.map(s => {
    const box = el("input", { type: "checkbox", class: "plot-check", title: "plot against time" });
    box.checked = gui.plot.traces.some(t => t.name === s.name);
    box.addEventListener("change", () => { if (box.checked) addTrace(s.name); else removeTrace(s.name); });
    const input = el("input", { class: "new-value", placeholder: s.type === "Boolean" ? "true/false" : "value" });
    const doWrite = () => writeSignal("write", s.name, input.value);
    input.addEventListener("keydown", e => { if (e.key === "Enter") doWrite(); });
    const valueCell = el("td", { class: "value" }), stateCell = el("td", { class: "state" });
    const tr = el("tr", { "data-signal": s.name, title: s.description || "" },
      el("td", {}, box), el("td", { class: "name", text: s.name }), el("td", { text: s.causality }),
      el("td", { text: s.type }), el("td", { text: s.unit }), valueCell, stateCell, el("td", {}, input),
      el("td", {},
        el("button", { class: "set-btn", text: "Set", title: s.writable ? "set at the next tick" : "this signal is not writable: override it", onclick: doWrite }),
        el("button", { class: "override-btn", text: "Override", onclick: () => writeSignal("override", s.name, input.value) }),
        el("button", { class: "release-btn", text: "Release", onclick: () => writeSignal("release", s.name) })));
    return { s, tr, valueCell, stateCell, shown: true, forced: null };
  });
  for (const r of gui.rows) tbody.append(r.tr);
  applyFilter();
}

function applyFilter() {
  const q = $("#filter-name").value.trim().toLowerCase(), unit = $("#filter-unit").value.trim().toLowerCase();
  const comp = $("#filter-component").value, caus = $("#filter-causality").value;
  let n = 0;
  for (const r of gui.rows || []) {
    const s = r.s;
    r.shown = (!q || s.name.toLowerCase().includes(q) || (s.description || "").toLowerCase().includes(q))
      && (!unit || (s.unit || "").toLowerCase() === unit || (s.unit || "").toLowerCase().includes(unit))
      && (!comp || s.owner === comp) && (!caus || s.causality === caus);
    r.tr.hidden = !r.shown; n += r.shown;
  }
  $("#signal-count").textContent = `${n} of ${(gui.rows || []).length} signals`;
  updateSignalValues();
}

function updateSignalValues() {
  if (!gui.snap || !gui.rows || !$("#view-signals").classList.contains("active")) return;
  for (const r of gui.rows) {
    if (!r.shown) continue;
    r.valueCell.textContent = fmt(value(r.s.name));
    const f = forced(r.s.name);
    if (f !== r.forced) {
      r.forced = f; r.tr.classList.toggle("forced", f);
      r.stateCell.innerHTML = f ? '<span class="forced-badge">forced</span>' : "";
    }
  }
}

async function writeSignal(kind, name, val) {
  if (!gui.system) { say("no system is selected", "error"); return; }
  const body = kind === "release" ? { signal: name } : { signal: name, value: val };
  const r = await api(`/api/systems/${encodeURIComponent(gui.system)}/${kind}`, body);
  if (r) say(r.message);
}

// ---- plots --------------------------------------------------------------------------------------
function addTrace(name) {
  if (!(name in gui.index)) { say(`no signal '${name}' in system '${gui.system}'`, "error"); return false; }
  gui.plot.add(name); renderLegend(); syncChecks(); return true;
}
function removeTrace(name) { gui.plot.remove(name); renderLegend(); syncChecks(); }
function syncChecks() {
  const on = new Set(gui.plot.traces.map(t => t.name));
  for (const r of gui.rows || []) r.tr.querySelector(".plot-check").checked = on.has(r.s.name);
}
function renderLegend() {
  const lg = $("#legend"); lg.innerHTML = "";
  for (const t of gui.plot.traces) {
    const swatch = el("span", { class: "swatch" }); swatch.style.background = t.color;
    lg.append(el("span", { class: "item", "data-trace": t.name }, swatch, el("span", { text: t.name + " = " }),
      el("span", { class: "trace-value" }), el("button", { class: "remove", text: "x", onclick: () => removeTrace(t.name) })));
  }
}
function updateLegend() {
  for (const item of document.querySelectorAll("#legend .item")) {
    const name = item.getAttribute("data-trace");
    item.querySelector(".trace-value").textContent = fmt(value(name)) + (forced(name) ? " (forced)" : "");
  }
}

// ---- system diagram -----------------------------------------------------------------------------
const SVG = "http://www.w3.org/2000/svg";
function svg(tag, attrs = {}, text) {
  const e = document.createElementNS(SVG, tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (text !== undefined) e.textContent = text;
  return e;
}

function diagramModel(cat) {
  const comps = cat.components.map(c => c.name), known = new Set(comps);
  const ownerOf = s => (known.has(s.owner) ? s.owner : "(system)");
  const byName = Object.fromEntries(cat.signals.map(s => [s.name, s]));
  const nodes = [...comps];
  const edges = new Map();  // "src>dst" -> [{from, to}]
  for (const s of cat.signals) {
    if (!s.driven_by) continue;
    const src = byName[s.driven_by] ? ownerOf(byName[s.driven_by]) : "(system)", dst = ownerOf(s);
    for (const n of [src, dst]) if (!nodes.includes(n)) nodes.push(n);
    const key = src + ">" + dst;
    if (!edges.has(key)) edges.set(key, { src, dst, links: [] });
    edges.get(key).links.push({ from: s.driven_by, to: s.name });
  }
  // layers: longest path from the sources, ignoring the edges that close a loop
  const out = {}; for (const n of nodes) out[n] = [];
  for (const e of edges.values()) if (e.src !== e.dst) out[e.src].push(e.dst);
  const layer = {}, state = {};
  const order = [];
  const visit = n => { if (state[n]) return; state[n] = 1; for (const m of out[n]) visit(m); state[n] = 2; order.push(n); };
  for (const n of nodes) visit(n);
  order.reverse();
  const pos = Object.fromEntries(order.map((n, i) => [n, i]));
  for (const n of order) layer[n] = layer[n] || 0;
  for (const n of order) for (const m of out[n]) if (pos[m] > pos[n]) layer[m] = Math.max(layer[m] || 0, layer[n] + 1);
  return { nodes, edges: [...edges.values()], layer };
}

function buildDiagram() {
  const cat = gui.catalog, root = $("#diagram");
  root.innerHTML = "";
  const m = diagramModel(cat);
  // the components on an ellipse, in the order of the signal flow; connections as chords
  const order = m.nodes.slice().sort((a, b) => (m.layer[a] || 0) - (m.layer[b] || 0));
  const W = 170, H = 70, VW = 1300, VH = Math.max(520, 140 + order.length * 60);
  const cx = VW / 2, cy = VH / 2, rx = order.length > 1 ? VW / 2 - W / 2 - 30 : 0, ry = order.length > 1 ? VH / 2 - H / 2 - 20 : 0;
  const place = {};
  order.forEach((n, i) => {
    const a = Math.PI + 2 * Math.PI * i / order.length;
    place[n] = { x: cx + rx * Math.cos(a) - W / 2, y: cy - ry * Math.sin(a) - H / 2 };
  });
  root.setAttribute("viewBox", `0 0 ${VW} ${VH}`);
  const defs = svg("defs"); const mk = svg("marker", { id: "arrow", viewBox: "0 0 10 10", refX: 10, refY: 5, markerWidth: 7, markerHeight: 7, orient: "auto-start-reverse" });
  mk.append(svg("path", { d: "M 0 0 L 10 5 L 0 10 z", fill: "#57606a" })); defs.append(mk); root.append(defs);
  gui.diagram = { boxes: {}, labels: [] };
  const edgeLayer = svg("g"), labelLayer = svg("g"), boxLayer = svg("g");
  root.append(edgeLayer, boxLayer, labelLayer);
  const keys = new Set(m.edges.map(e => e.src + ">" + e.dst));
  const border = (p, dx, dy) => {  // where the ray from the box centre along (dx, dy) leaves the box
    const kx = dx ? (W / 2 + 4) / Math.abs(dx) : Infinity, ky = dy ? (H / 2 + 4) / Math.abs(dy) : Infinity, k = Math.min(kx, ky);
    return [p.x + W / 2 + dx * k, p.y + H / 2 + dy * k];
  };
  for (const e of m.edges) {
    const a = place[e.src], b = place[e.dst];
    const g = svg("g", { class: "edge", "data-src": e.src, "data-dst": e.dst });
    let lx, ly;
    if (e.src === e.dst) {
      g.append(svg("path", { d: `M ${a.x + W * 0.3} ${a.y} C ${a.x + W * 0.3} ${a.y - 50}, ${a.x + W * 0.7} ${a.y - 50}, ${a.x + W * 0.7} ${a.y - 4}`, "marker-end": "url(#arrow)" }));
      lx = a.x + W / 2; ly = a.y - 44;
    } else {
      let dx = b.x - a.x, dy = b.y - a.y; const len = Math.hypot(dx, dy) || 1; dx /= len; dy /= len;
      const off = keys.has(e.dst + ">" + e.src) ? 9 : 0, nx = -dy * off, ny = dx * off;
      const [x1, y1] = border(a, dx, dy), [x2, y2] = border(b, -dx, -dy);
      g.append(svg("path", { d: `M ${x1 + nx} ${y1 + ny} L ${x2 + nx} ${y2 + ny}`, "marker-end": "url(#arrow)" }));
      lx = x1 + (x2 - x1) * 0.35 + nx * 2.5; ly = y1 + (y2 - y1) * 0.35 + ny * 2.5;
    }
    edgeLayer.append(g);
    const shown = e.links.slice(0, 3), more = e.links.length - shown.length;
    const lines = shown.length + (more > 0 ? 1 : 0), lg = svg("g", { class: "edge", "data-src": e.src, "data-dst": e.dst });
    const bg = svg("rect", { x: lx - 95, y: ly - lines * 6.5 - 2, width: 190, height: lines * 13 + 3, fill: "#ffffffd0", rx: 3 });
    lg.append(bg);
    shown.forEach((l, i) => {
      const t = svg("text", { x: lx, y: ly - lines * 6.5 + 10 + i * 13, "text-anchor": "middle", "data-link": l.to });
      lg.append(t); gui.diagram.labels.push({ t, link: l });
    });
    if (more > 0) lg.append(svg("text", { x: lx, y: ly - lines * 6.5 + 10 + shown.length * 13, "text-anchor": "middle" }, `+${more} more`));
    labelLayer.append(lg);
  }
  for (const n of m.nodes) {
    const p = place[n], comp = cat.components.find(c => c.name === n);
    const g = svg("g", { class: "box", "data-component": n, transform: `translate(${p.x},${p.y})` });
    const rect = svg("rect", { width: W, height: H, fill: "#ddf4ff" });
    g.append(rect, svg("text", { x: 10, y: 18, class: "title" }, n));
    g.append(svg("text", { x: 10, y: 34 }, comp ? `${comp.fmu || comp.model_name}  FMI ${comp.fmi_version}` : "system connectors"));
    if (comp) g.append(svg("text", { x: 10, y: 49 }, `rate ${comp.rate} (${fmt(comp.rate * cat.base_step)} s)`));
    const v = svg("text", { x: 10, y: 64, class: "color-value" }, "");
    g.append(v);
    boxLayer.append(g);
    gui.diagram.boxes[n] = { rect, v };
  }
  // colour-by choices: variable names that components have
  const vars = {};
  for (const s of cat.signals) {
    const i = s.name.indexOf(".");
    if (i > 0 && cat.components.some(c => c.name === s.owner)) { const v = s.name.slice(i + 1); vars[v] = (vars[v] || 0) + 1; }
  }
  const sel = $("#color-by"), keep = sel.value; sel.innerHTML = ""; sel.append(el("option", { value: "", text: "(nothing)" }));
  const names = Object.keys(vars).sort((a, b) => vars[b] - vars[a] || a.localeCompare(b));
  for (const v of names) sel.append(el("option", { value: v, text: `${v} (${vars[v]} component${vars[v] > 1 ? "s" : ""})` }));
  if (names.includes(keep)) sel.value = keep;
}

function heat(f) {  // 0 blue .. 1 red
  const h = (1 - Math.max(0, Math.min(1, f))) * 220;
  return `hsl(${h}, 75%, 72%)`;
}

function updateDiagramValues() {
  if (!gui.diagram || !gui.snap || !$("#view-diagram").classList.contains("active")) return;
  for (const { t, link } of gui.diagram.labels) {
    const short = link.to.slice(link.to.indexOf(".") + 1);
    t.textContent = `${short} = ${fmt(value(link.to))}`;
    t.classList.toggle("forced", forced(link.to) || forced(link.from));
  }
  const v = $("#color-by").value, vals = {};
  for (const n of Object.keys(gui.diagram.boxes)) { const x = num(value(`${n}.${v}`)); if (v && x !== null) vals[n] = x; }
  const xs = Object.values(vals), lo = Math.min(...xs), hi = Math.max(...xs);
  for (const [n, b] of Object.entries(gui.diagram.boxes)) {
    if (n in vals) {
      b.rect.setAttribute("fill", heat(hi > lo ? (vals[n] - lo) / (hi - lo) : 0.5));
      b.v.textContent = `${v} = ${fmt(vals[n])}${forced(`${n}.${v}`) ? " (forced)" : ""}`;
    } else { b.rect.setAttribute("fill", v ? "#eaeef2" : "#ddf4ff"); b.v.textContent = ""; }
  }
  $("#color-scale").textContent = xs.length ? `blue ${fmt(lo)} .. red ${fmt(hi)}` : (v ? "no component has it" : "");
}

// ---- statistics and events ----------------------------------------------------------------------
function onStats(st) {
  gui.stats = st;
  $("#deadline-misses").textContent = st.deadline_misses; $("#stats-ticks").textContent = st.ticks;
  const rows = [["tick turnaround", st.turnaround], ...Object.entries(st.components)];
  const maxP99 = Math.max(1, ...rows.map(([, r]) => r.p99 || 0));
  const tbody = $("#stats-table tbody"); tbody.innerHTML = "";
  for (const [name, r] of rows) {
    const bar = el("span", { class: "bar" + (r.misses ? " miss" : "") }); bar.style.width = `${Math.round(200 * Math.log10(1 + (r.p99 || 0)) / Math.log10(1 + maxP99))}px`;
    const f = k => (r[k] === undefined ? "-" : fmt(r[k]));
    tbody.append(el("tr", { "data-stat": name }, el("td", { text: name }), el("td", { text: f("count") }), el("td", { text: f("min") }),
      el("td", { text: f("median") }), el("td", { text: f("p99") }), el("td", { text: f("p99.9") }), el("td", { text: f("max") }),
      el("td", { text: r.mean === undefined ? "-" : r.mean.toFixed(1) }), el("td", { text: f("misses") }), el("td", {}, bar)));
  }
}

function onEvents(events) {
  gui.events = events;
  const tbody = $("#events-table tbody"); tbody.innerHTML = "";
  for (const e of events.slice().reverse().slice(0, 500))
    tbody.append(el("tr", {}, el("td", { text: e.tick }), el("td", { text: fmt(e.time) }), el("td", { text: e.kind }),
      el("td", { text: e.name || "" }), el("td", { text: fmt(e.value) })));
}

// ---- wiring ---------------------------------------------------------------------------------------
function showView(name) {
  for (const t of document.querySelectorAll(".tab")) t.classList.toggle("active", t.dataset.view === name);
  for (const v of document.querySelectorAll(".view")) v.classList.toggle("active", v.id === `view-${name}`);
  updateSignalValues(); updateDiagramValues();
  runHooks("view", name);
}

function frame(ts) {
  if ($("#view-plots").classList.contains("active")) { gui.plot.draw(); gui.xy.draw(); }
  runHooks("frame", ts);
  gui.frameTimes.push(ts); while (gui.frameTimes.length && ts - gui.frameTimes[0] > 1000) gui.frameTimes.shift();
  requestAnimationFrame(frame);
}

window.addEventListener("DOMContentLoaded", () => {
  gui.plot = new TimePlot($("#timeplot")); gui.xy = new XYPlot($("#xyplot"));
  for (const t of document.querySelectorAll(".tab")) t.addEventListener("click", () => showView(t.dataset.view));
  $("#system-select").addEventListener("change", e => { if (e.target.value) openSystem(e.target.value); });
  $("#refresh-systems").addEventListener("click", () => refreshSystems());
  $("#pause-btn").addEventListener("click", () => control("pause"));
  $("#resume-btn").addEventListener("click", () => control("resume"));
  $("#step-btn").addEventListener("click", () => control("step", { n: $("#step-n").value }));
  $("#stop-btn").addEventListener("click", () => { if (confirm(`Stop system '${gui.system}'?`)) control("stop"); });
  $("#rtf-btn").addEventListener("click", () => control("rtf", { rtf: $("#rtf-input").value }));
  $("#rt-off-btn").addEventListener("click", () => control("rtf", { rtf: 0 }));
  $("#start-btn").addEventListener("click", async () => {
    const r = await api("/api/start", { file: $("#start-file").value, name: $("#start-name").value || undefined });
    if (r) { say(r.message); gui.system = null; await refreshSystems(r.name); }
  });
  for (const id of ["#filter-name", "#filter-unit"]) $(id).addEventListener("input", applyFilter);
  for (const id of ["#filter-component", "#filter-causality"]) $(id).addEventListener("change", applyFilter);
  const addFromBox = () => { const n = $("#trace-add").value.trim(); if (n && addTrace(n)) $("#trace-add").value = ""; };
  $("#trace-add-btn").addEventListener("click", addFromBox);
  $("#trace-add").addEventListener("keydown", e => { if (e.key === "Enter") addFromBox(); });
  $("#trace-clear").addEventListener("click", () => { gui.plot.clear(); renderLegend(); syncChecks(); });
  $("#plot-window").addEventListener("change", e => {
    const w = Number(e.target.value); if (w > 0) gui.plot.window = w; else say("the window must be a positive number of seconds", "error");
  });
  $("#xy-set").addEventListener("click", () => {
    const x = $("#xy-x").value.trim(), y = $("#xy-y").value.trim();
    for (const n of [x, y]) if (!(n in gui.index)) { say(`no signal '${n}' in system '${gui.system}'`, "error"); return; }
    gui.xy.set(x, y);
  });
  $("#xy-clear").addEventListener("click", () => gui.xy.set(gui.xy.x, gui.xy.y));
  $("#color-by").addEventListener("change", updateDiagramValues);
  refreshSystems();
  setInterval(() => { if (!gui.system) refreshSystems(); }, 2000);  // a system started after the page
  requestAnimationFrame(frame);
});
