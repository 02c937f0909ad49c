// The I/O view: the bridges' mapping of the open system (endpoints as JSON, one editable
// row per route), checked by the server with the mapping file's own validation (every
// problem listed at once), saved into the system's folder, applied (bridges restarted),
// and each endpoint's health from the RTDB, refreshed twice a second while the view is open.
"use strict";

(function () {
  const q = sel => document.querySelector(sel);
  const io = window.ioPage = { system: null, file: null, files: [], health: [], timer: null };
  const COLS = ["signal", "endpoint", "field", "direction", "rate", "scale", "offset", "unit"];

  function mk(tag, attrs = {}, ...kids) {
    const e = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs)) {
      if (k === "class") e.className = v; else if (k === "text") e.textContent = v;
      else if (k.startsWith("on")) e.addEventListener(k.slice(2), v); else e.setAttribute(k, v);
    }
    for (const k of kids) e.append(k);
    return e;
  }

  function build() {
    const v = q("#view-io");
    v.innerHTML = "";
    v.append(
      mk("div", { class: "row" },
        mk("label", { text: "mapping file " }, mk("input", { id: "io-file", list: "io-files", size: "18" })),
        mk("datalist", { id: "io-files" }),
        mk("button", { id: "io-load", text: "Open", onclick: () => load(q("#io-file").value.trim()) }),
        mk("button", { id: "io-add-row", text: "Add row", onclick: () => addRow({ direction: "in" }) }),
        mk("button", { id: "io-check", text: "Check", onclick: () => send("check") }),
        mk("button", { id: "io-save", text: "Save", onclick: () => send("save") }),
        mk("button", { id: "io-apply", text: "Apply to the running system", onclick: apply }),
        mk("span", { id: "io-message", role: "status" })),
      mk("p", { id: "io-where", class: "note" }),
      mk("ul", { id: "io-problems" }),
      mk("h3", { text: "Endpoints (JSON, as in the file)" }),
      mk("textarea", { id: "io-endpoints", rows: "7", cols: "110", spellcheck: "false" }),
      mk("h3", { text: "Routes" }),
      mk("table", { id: "io-rows" },
        mk("thead", {}, mk("tr", {}, ...["#", ...COLS, "stale policy", "timeout [s]", "stale value", ""].map(
          t => mk("th", { text: t })))),
        mk("tbody")),
      mk("h3", { text: "Endpoint health (from the RTDB)" }),
      mk("table", { id: "io-health" },
        mk("thead", {}, mk("tr", {}, ...["endpoint", "type", "bridge pid", "rates [Hz]", "rx/s", "tx/s", "rx", "tx",
          "last packet age [s]", "stale count", "stale now", "bad", "dropped", "last bad"].map(t => mk("th", { text: t })))),
        mk("tbody")));
  }

  function msg(text, kind = "ok") { const m = q("#io-message"); m.textContent = text; m.className = kind; }

  function showProblems(list) {
    const ul = q("#io-problems"); ul.innerHTML = "";
    for (const r of document.querySelectorAll("#io-rows tbody tr")) r.classList.remove("bad");
    for (const p of list || []) {
      ul.append(mk("li", { class: "problem", text: p }));
      const m = /mappings\[(\d+)\]/.exec(p);
      if (m) { const row = document.querySelectorAll("#io-rows tbody tr")[Number(m[1])]; if (row) row.classList.add("bad"); }
    }
  }

  function addRow(entry) {
    const tb = q("#io-rows tbody");
    const tr = mk("tr", { class: "io-row" });
    tr.append(mk("td", { class: "idx", text: String(tb.children.length) }));
    for (const c of COLS) {
      const val = entry[c] === undefined || entry[c] === null ? "" : String(entry[c]);
      let input;
      if (c === "direction") {
        input = mk("select", { "data-col": c }, mk("option", { value: "in", text: "in" }), mk("option", { value: "out", text: "out" }));
        input.value = val || "in";
      } else input = mk("input", { "data-col": c, value: val, size: c === "signal" ? "22" : (c === "field" || c === "endpoint" ? "12" : "6") });
      tr.append(mk("td", {}, input));
    }
    const st = entry.stale || {};
    const pol = mk("select", { "data-col": "stale.policy" }, ...["", "hold", "default", "stop"].map(
      p => mk("option", { value: p, text: p || "(none)" })));
    pol.value = entry.stale ? (st.policy || "hold") : "";
    tr.append(mk("td", {}, pol),
      mk("td", {}, mk("input", { "data-col": "stale.timeout", size: "5", value: st.timeout === undefined ? "" : String(st.timeout) })),
      mk("td", {}, mk("input", { "data-col": "stale.value", size: "5", value: st.value === undefined || st.value === null ? "" : String(st.value) })),
      mk("td", {}, mk("button", { class: "io-remove", text: "Remove", onclick: () => { tr.remove(); renumber(); } })));
    tb.append(tr);
  }

  function renumber() { document.querySelectorAll("#io-rows tbody tr .idx").forEach((td, i) => { td.textContent = String(i); }); }

  // a cell's text as the file would hold it: a number when it reads as one, else the text
  // (so that the server's validation names what is wrong with it)
  function cell(text) { const t = text.trim(); if (t === "") return undefined; const n = Number(t); return Number.isFinite(n) ? n : t; }

  function documentOf() {
    let endpoints;
    const text = q("#io-endpoints").value.trim() || "{}";
    try { endpoints = JSON.parse(text); } catch (e) { return { error: `endpoints: not valid JSON (${e.message}); fix the text` }; }
    const mappings = [];
    for (const tr of document.querySelectorAll("#io-rows tbody tr")) {
      const m = {};
      for (const inp of tr.querySelectorAll("[data-col]")) {
        const col = inp.dataset.col;
        if (col.startsWith("stale.")) continue;
        const v = ["signal", "endpoint", "field", "unit", "direction"].includes(col) ? (inp.value.trim() || undefined) : cell(inp.value);
        if (v !== undefined) m[col] = v;
      }
      const policy = tr.querySelector('[data-col="stale.policy"]').value;
      if (policy) {
        m.stale = { policy };
        const t = cell(tr.querySelector('[data-col="stale.timeout"]').value), sv = cell(tr.querySelector('[data-col="stale.value"]').value);
        if (t !== undefined) m.stale.timeout = t;
        if (sv !== undefined) m.stale.value = sv;
      }
      mappings.push(m);
    }
    return { document: { endpoints, mappings } };
  }

  async function post(path, payload) {
    let resp, data = null;
    try {
      resp = await fetch(path, { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(payload) });
    } catch (e) { msg("the rtcosim gui server does not answer", "error"); return null; }
    try { data = await resp.json(); } catch (e) { data = null; }
    if (!resp.ok) {
      showProblems((data && data.problems) || [(data && data.error) || `request failed (HTTP ${resp.status})`]);
      msg((data && data.error) || `request failed (HTTP ${resp.status})`, "error");
      return null;
    }
    showProblems([]);
    return data;
  }

  async function send(what) {
    const d = documentOf();
    if (d.error) { showProblems([d.error]); msg("1 problem(s) in the mapping", "error"); return null; }
    const file = q("#io-file").value.trim();
    const r = await post(`/api/systems/${encodeURIComponent(io.system)}/io/${what}`, { file, document: d.document });
    if (r) { msg(r.message); if (what === "save" && !io.files.includes(file)) { io.files.push(file); fillFiles(); } }
    return r;
  }

  async function apply() {
    const r = await post(`/api/systems/${encodeURIComponent(io.system)}/io/apply`, { file: q("#io-file").value.trim() });
    if (r) { msg(r.message); refreshHealth(); }
  }

  function fillFiles() { const dl = q("#io-files"); dl.innerHTML = ""; for (const f of io.files) dl.append(mk("option", { value: f })); }

  async function load(file) {
    if (!io.system) return;
    const resp = await fetch(`/api/systems/${encodeURIComponent(io.system)}/io` + (file ? `?file=${encodeURIComponent(file)}` : ""));
    let data = null;
    try { data = await resp.json(); } catch (e) { data = null; }
    if (!resp.ok || !data) { msg((data && data.error) || `request failed (HTTP ${resp.status})`, "error"); return; }
    io.file = data.file; io.files = data.files;
    fillFiles();
    q("#io-file").value = data.file;
    q("#io-where").textContent = `folder ${data.folder}` + (data.running.length ? ` · bridges running: ${data.running.join(", ")}` : " · no bridges running");
    q("#io-endpoints").value = JSON.stringify(data.document.endpoints || {}, null, 1);
    q("#io-rows tbody").innerHTML = "";
    for (const m of data.document.mappings || []) addRow(m);
    showProblems([]);
    if (data.note) msg(data.note, "error"); else msg("");
    renderHealth(data.health);
  }

  function age(v) { return v === null || v === undefined ? "-" : Number(v).toFixed(3); }

  function renderHealth(list) {
    io.health = list || [];
    const tb = q("#io-health tbody"); tb.innerHTML = "";
    for (const b of io.health) {
      for (const ep of b.endpoints || []) {
        const tr = mk("tr", { "data-endpoint": ep.name },
          ...[ep.name, ep.type, b.pid, (ep.rates_hz || []).join(", ") || "-", ep.rx_hz, ep.tx_hz, ep.rx, ep.tx,
            age(ep.last_rx_age), ep.stale_count, (ep.stale || []).join(", "), ep.bad, ep.dropped, ep.last_bad || ""].map(
            (t, i) => mk("td", { class: ["name", "type", "pid", "rates", "rxhz", "txhz", "rx", "tx", "age", "stale-count",
              "stale-now", "bad", "dropped", "last-bad"][i], text: t === undefined || t === null ? "-" : String(t) })));
        if ((ep.stale || []).length) tr.classList.add("stale");
        tb.append(tr);
      }
    }
    if (!tb.children.length) tb.append(mk("tr", {}, mk("td", { colspan: "14", text: "no bridges are running for this system" })));
  }

  async function refreshHealth() {
    if (!io.system) return;
    try {
      const resp = await fetch(`/api/systems/${encodeURIComponent(io.system)}/io/health`);
      if (resp.ok) renderHealth((await resp.json()).health);
    } catch (e) { /* the server is gone: the main page says so */ }
  }

  function tick() {
    const active = q("#view-io").classList.contains("active");
    const sys = window.gui && window.gui.system;
    if (active && sys && sys !== io.system) { io.system = sys; load(); return; }
    if (active) refreshHealth();
  }

  window.addEventListener("DOMContentLoaded", () => {
    build();
    io.timer = setInterval(tick, 500);
    const tab = document.querySelector('nav .tab[data-view="io"]');
    if (tab) tab.addEventListener("click", () => setTimeout(tick, 0));
  });
})();
