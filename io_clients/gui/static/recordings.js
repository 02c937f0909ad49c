// Recordings view: record the shown system into the server's recordings folder, list the
// recordings with their metadata, play one back into an RTDB (speed, pause, seek, loop, through
// the player's play.* signals), and compare two (the tolerance report and plot of `rtcosim compare`).
"use strict";

const rec = gui.rec = { list: null, mine: new Set(), lastCompare: null };

function fmtBytes(n) {
  return n >= 1e6 ? `${(n / 1e6).toFixed(1)} MB` : n >= 1e3 ? `${(n / 1e3).toFixed(1)} kB` : `${n} B`;
}

async function refreshRecordings() {
  const data = await api("/api/recordings");
  if (!data) return;
  rec.list = data;
  $("#rec-folder").textContent = data.folder;
  for (const f of [...rec.mine]) if (!data.active.includes(f)) rec.mine.delete(f);
  const recordingHere = [...rec.mine];
  $("#rec-stop").disabled = !recordingHere.length;
  $("#rec-status").textContent = recordingHere.length ? `recording into ${recordingHere.join(", ")}` : "";
  const keepA = $("#cmp-a").value, keepB = $("#cmp-b").value;
  const tbody = $("#rec-table tbody"); tbody.innerHTML = "";
  const done = data.recordings.filter(r => !r.recording).map(r => r.file);
  for (const id of ["#cmp-a", "#cmp-b"]) {
    const sel = $(id); sel.innerHTML = "";
    for (const f of done) sel.append(el("option", { value: f, text: f }));
  }
  if (done.includes(keepA)) $("#cmp-a").value = keepA;
  if (done.includes(keepB)) $("#cmp-b").value = keepB; else if (done.length > 1) $("#cmp-b").value = done[1];
  for (const r of data.recordings) {
    const span = r.ticks ? `${fmt(r.first_time)} .. ${fmt(r.last_time)}` : (r.recording ? "" : "-");
    const ended = r.recording ? "recording" : (r.complete ? (r.end_reason || "complete") : "incomplete");
    const pickA = el("input", { type: "radio", name: "cmp-a-pick", title: "compare: a" });
    const pickB = el("input", { type: "radio", name: "cmp-b-pick", title: "compare: b" });
    pickA.disabled = pickB.disabled = r.recording;
    pickA.checked = $("#cmp-a").value === r.file; pickB.checked = $("#cmp-b").value === r.file;
    pickA.addEventListener("change", () => { $("#cmp-a").value = r.file; });
    pickB.addEventListener("change", () => { $("#cmp-b").value = r.file; });
    const actions = el("td", {});
    if (r.recording) actions.append(el("button", { class: "rec-stop-row danger", text: "Stop", onclick: () => stopRecording(r.file) }));
    else actions.append(el("button", { class: "play-btn", text: "Play", onclick: () => playRecording(r.file) }));
    tbody.append(el("tr", { "data-file": r.file },
      el("td", {}, pickA), el("td", {}, pickB), el("td", { class: "file", text: r.file }), el("td", { text: r.system || r.database || "-", title: r.database ? `database ${r.database}` : "" }),
      el("td", { text: r.ticks ?? "-" }), el("td", { text: span }), el("td", { text: r.signals ?? "-" }),
      el("td", { text: r.events ?? "-" }), el("td", { text: fmtBytes(r.bytes) }),
      el("td", { class: r.recording ? "recording" : "", text: ended + (r.ticks_lost ? `, ${r.ticks_lost} ticks lost` : "") }),
      el("td", { class: "note", text: r.note || "" }), actions));
  }
}

async function startRecording() {
  if (!gui.system) { say("no system is selected: choose one to record", "error"); return; }
  const r = await api("/api/recordings/start", { system: gui.system, file: $("#rec-file").value, client: gui.client,
                                                 signals: $("#rec-signals").value });
  if (!r) return;
  rec.mine.add(r.file); say(r.message); $("#rec-file").value = "";
  await refreshRecordings();
}

async function stopRecording(file) {
  const files = file ? [file] : [...rec.mine];
  for (const f of files) {
    const r = await api("/api/recordings/stop", { file: f });
    if (r) { rec.mine.delete(f); say(r.message); }
  }
  await refreshRecordings();
}

async function playRecording(file) {
  const r = await api("/api/recordings/play", { file, speed: $("#play-speed").value, loop: $("#play-loop").checked });
  if (!r) return;
  say(r.message);
  gui.system = null;
  await refreshSystems(r.name);
}

// ---- the player's controls (shown when the system is a playback: it has play.* signals) ----------------
function isPlayer() { return gui.catalog && "play.paused" in gui.index && "play.seek" in gui.index; }
async function playerWrite(signal, value) {
  if (!isPlayer()) { say("the system shown is not a playback", "error"); return; }
  const r = await api(`/api/systems/${encodeURIComponent(gui.system)}/write`, { signal, value });
  if (r) say(r.message);
}
function checkedNumber(text, what, positive) {
  const v = Number(String(text).trim());
  if (String(text).trim() === "" || !Number.isFinite(v) || (positive ? v <= 0 : v < 0)) {
    say(`${what}: '${text}' is not a ${positive ? "positive" : "non-negative"} number`, "error"); return null;
  }
  return v;
}

gui.hooks.open.push(cat => {
  const p = isPlayer();
  $("#pb-panel").hidden = !p;
  if (p) {
    $("#pb-name").textContent = cat.name;
    const seek = $("#pb-seek");
    seek.min = cat.start_time; seek.max = cat.stop_time ?? cat.start_time; seek.step = cat.base_step;
  }
});
gui.hooks.snap.push(() => {
  if (!isPlayer()) return;
  $("#pb-time").textContent = fmt(value("play.time")); $("#pb-loops").textContent = fmt(value("play.loops"));
  if (document.activeElement !== $("#pb-seek")) $("#pb-seek").value = value("play.time");
});
gui.hooks.view.push(name => { if (name === "recordings") refreshRecordings(); });

// ---- compare ------------------------------------------------------------------------------------------
async function compareRecordings() {
  const a = $("#cmp-a").value, b = $("#cmp-b").value;
  if (!a || !b) { say("choose two recordings to compare (a and b)", "error"); return; }
  $("#cmp-summary").textContent = "comparing ...";
  const r = await api("/api/recordings/compare", { a, b, signals: $("#cmp-signals").value,
                                                   tol: $("#cmp-tol").value, rtol: $("#cmp-rtol").value });
  $("#cmp-summary").textContent = "";
  if (!r) return;
  rec.lastCompare = r;
  $("#cmp-summary").textContent = `${r.a} vs ${r.b}: ${r.message}`;
  $("#cmp-summary").className = r.failed ? "fail" : "pass";
  const notes = $("#cmp-notes"); notes.innerHTML = "";
  for (const n of r.notes) notes.append(el("li", { text: n }));
  const tbody = $("#cmp-table tbody"); tbody.innerHTML = "";
  for (const x of r.results)
    tbody.append(el("tr", { "data-signal": x.name }, el("td", { text: x.name }), el("td", { text: x.unit }),
      el("td", { text: x.points }), el("td", { text: fmt(x.max_abs) }), el("td", { text: fmt(x.rms) }),
      el("td", { text: fmt(x.t_worst) }), el("td", { class: x.passed ? "pass" : "fail", text: x.passed ? "pass" : "FAIL" }),
      el("td", { class: "note", text: x.note })));
  const img = $("#cmp-plot");
  if (r.plot) { img.src = `data:image/png;base64,${r.plot}`; img.hidden = false; } else img.hidden = true;
}

window.addEventListener("DOMContentLoaded", () => {
  $("#rec-start").addEventListener("click", startRecording);
  $("#rec-file").addEventListener("keydown", e => { if (e.key === "Enter") startRecording(); });
  $("#rec-stop").addEventListener("click", () => stopRecording());
  $("#cmp-btn").addEventListener("click", compareRecordings);
  $("#pb-pause").addEventListener("click", () => playerWrite("play.paused", 1));
  $("#pb-resume").addEventListener("click", () => playerWrite("play.paused", 0));
  $("#pb-speed-btn").addEventListener("click", () => {
    const v = checkedNumber($("#pb-speed").value, "speed", true); if (v !== null) playerWrite("play.speed", v);
  });
  $("#pb-seek").addEventListener("change", e => playerWrite("play.seek", Number(e.target.value)));
  $("#pb-seek-btn").addEventListener("click", () => {
    const v = checkedNumber($("#pb-seek-t").value, "seek time", false); if (v !== null) playerWrite("play.seek", v);
  });
  $("#pb-stop").addEventListener("click", () => control("stop"));
  setInterval(() => { if ($("#view-recordings").classList.contains("active")) refreshRecordings(); }, 2000);
});
