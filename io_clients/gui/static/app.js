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
      el("td", { text: e.name || "" }),
      // a missed deadline carries its turnaround in ns
      el("td", { text: e.kind === "miss" ? `turnaround ${(e.value / 1e3).toFixed(1)} us` : fmt(e.value) })));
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
