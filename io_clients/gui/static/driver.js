// Driver station: keyboard (arrows or WASD) and the browser's Gamepad API mapped to the
// vehicle's driver inputs (ssp_configs/vehicle: throttle 0..1, brake_pedal_force N,
// steering_wheel_angle rad positive left, gear_selector 0 P 1 R 2 N 3 D), computed at the
// page's frame rate with rate limits and sent over the WebSocket when they change.
"use strict";

const GEARS = ["P", "R", "N", "D"];
const DRIVER_DEFAULTS = {
  // max: the value at full key/pedal; up: rate away from rest [unit/s]; down: rate back to rest
  throttle: { signal: "throttle", max: 1, up: 1.5, down: 3, keys: "ArrowUp / W", pad: "right trigger (button 7)" },
  brake: { signal: "brake_pedal_force", max: 400, up: 1200, down: 2400, keys: "ArrowDown / S",
           pad: "left trigger (button 6)" },
  // 1 rad at the wheel is 3.8 deg at the road wheels (steering ratio 15.1): ~0.35 g at 50 km/h
  steer: { signal: "steering_wheel_angle", max: 1, up: 1.5, down: 3, keys: "ArrowLeft / A (left), ArrowRight / D",
           pad: "left stick x (axis 0)" },
  gear: { signal: "gear_selector", max: 3, up: 0, down: 0, keys: "E up, Q down (P R N D)",
          pad: "bumpers (buttons 5 up, 4 down)" },
};
const drv = gui.driver = {
  map: JSON.parse(JSON.stringify(DRIVER_DEFAULTS)), keys: new Set(), value: { throttle: 0, brake: 0, steer: 0 },
  gear: null, sent: {}, last: null, sends: 0, frames: 0, padButtons: [], enabled: false,
};
const KEYMAP = { ArrowUp: "throttle", w: "throttle", W: "throttle", ArrowDown: "brake", s: "brake", S: "brake",
                 ArrowLeft: "left", a: "left", A: "left", ArrowRight: "right", d: "right", D: "right" };

function driverRows() {
  const tbody = $("#drv-map tbody"); tbody.innerHTML = "";
  for (const [ctl, m] of Object.entries(drv.map)) {
    const cell = (k, cls) => el("td", {}, el("input", { class: cls || "", "data-ctl": ctl, "data-key": k, value: m[k] }));
    tbody.append(el("tr", { "data-control": ctl }, el("td", { text: ctl }), cell("signal", "sig"),
      ctl === "gear" ? el("td", { text: "0..3" }) : cell("max"), ctl === "gear" ? el("td", { text: "-" }) : cell("up"),
      ctl === "gear" ? el("td", { text: "-" }) : cell("down"), el("td", { text: m.keys }), el("td", { text: m.pad }),
      el("td", { class: "sent", text: "-" })));
  }
}

// the mapping from the table, checked against the system's catalog: every problem at once
function applyDriverMapping() {
  const problems = [], next = JSON.parse(JSON.stringify(drv.map));
  for (const inp of document.querySelectorAll("#drv-map input")) {
    const ctl = inp.dataset.ctl, k = inp.dataset.key, text = inp.value.trim();
    inp.classList.remove("bad");
    if (k === "signal") {
      const s = gui.catalog && gui.catalog.signals[gui.index[text]];
      if (!text) { problems.push(`${ctl}: name a signal`); inp.classList.add("bad"); }
      else if (!s) { problems.push(`${ctl}: no signal '${text}' in system '${gui.system}'`); inp.classList.add("bad"); }
      else if (!s.writable) { problems.push(`${ctl}: '${text}' is not writable (${s.causality})`); inp.classList.add("bad"); }
      else if (s.type === "String") { problems.push(`${ctl}: '${text}' is a String, not a number`); inp.classList.add("bad"); }
      next[ctl].signal = text;
    } else {
      const v = Number(text);
      if (text === "" || !Number.isFinite(v) || v <= 0) {
        problems.push(`${ctl} ${k}: '${text}' is not a positive number`); inp.classList.add("bad");
      } else next[ctl][k] = v;
    }
  }
  if (problems.length) { say(`driver mapping not applied: ${problems.join("; ")}`, "error"); return false; }
  releaseDriver(); drv.map = next; drv.sent = {}; say("driver mapping applied"); return true;
}

function releaseDriver() { drv.keys.clear(); }

function typing(e) {
  const t = e.target; return t && (t.tagName === "INPUT" && t.type !== "checkbox" || t.tagName === "SELECT" || t.tagName === "TEXTAREA");
}

function toward(cur, target, up, down, dt) {
  // away from rest (|target| > |cur| on the same side) at `up`, toward rest at `down`
  const rate = (Math.abs(target) > Math.abs(cur) && Math.sign(target) !== -Math.sign(cur)) ? up : down;
  const step = rate * dt;
  return Math.abs(target - cur) <= step ? target : cur + Math.sign(target - cur) * step;
}

function gamepad() {
  const pads = navigator.getGamepads ? [...navigator.getGamepads()].filter(Boolean) : [];
  return pads[0] || null;
}

function driverFrame(ts) {
  const dt = drv.last === null ? 0 : Math.min(0.1, (ts - drv.last) / 1000);
  drv.last = ts;
  if (!gui.catalog) return;
  const m = drv.map, pad = gamepad();
  $("#drv-pad").textContent = pad ? `gamepad: ${pad.id}` : "no gamepad (press a button on one to connect it)";
  let thr = 0, brk = 0, steer = 0;
  if (drv.enabled) {
    if (drv.keys.has("throttle")) thr = 1;
    if (drv.keys.has("brake")) brk = 1;
    steer = (drv.keys.has("left") ? 1 : 0) - (drv.keys.has("right") ? 1 : 0);
    if (pad) {
      const b = i => (pad.buttons[i] ? pad.buttons[i].value : 0);
      thr = Math.max(thr, b(7)); brk = Math.max(brk, b(6));
      const ax = pad.axes.length ? pad.axes[0] : 0;
      if (Math.abs(ax) > 0.05) steer = -ax;  // stick right = steer right = negative angle
      const pressed = [4, 5].map(i => !!(pad.buttons[i] && pad.buttons[i].pressed));
      if (pressed[1] && !drv.padButtons[1]) shiftGear(+1);
      if (pressed[0] && !drv.padButtons[0]) shiftGear(-1);
      drv.padButtons = pressed;
    }
  }
  const v = drv.value;
  v.throttle = toward(v.throttle, thr * m.throttle.max, m.throttle.up, m.throttle.down, dt);
  v.brake = toward(v.brake, brk * m.brake.max, m.brake.up, m.brake.down, dt);
  v.steer = toward(v.steer, steer * m.steer.max, m.steer.up, m.steer.down, dt);
  drv.frames++;
  if (drv.gear === null) { const g = value(m.gear.signal); if (typeof g === "number") drv.gear = g; }
  // send what changed (rounded: the event log keeps every write)
  const out = {};
  const put = (ctl, x, digits) => {
    const q = Number(x.toFixed(digits));
    if (drv.sent[ctl] !== q && m[ctl].signal in gui.index) out[m[ctl].signal] = q;
    return q;
  };
  // (also after "drive" is unticked, until the values are back at rest and that is sent)
  if (drv.enabled || Object.values(v).some(x => x !== 0) || ["throttle", "brake", "steer"].some(c => drv.sent[c])) {
    const qs = { throttle: put("throttle", v.throttle, 3), brake: put("brake", v.brake, 1), steer: put("steer", v.steer, 3) };
    if (drv.gear !== null && drv.enabled) qs.gear = put("gear", drv.gear, 0);
    // rest: what the server writes if this page goes away mid-drive (pedals released, wheel straight)
    const rest = {};
    for (const c of ["throttle", "brake", "steer"]) if (m[c].signal in gui.index) rest[m[c].signal] = 0;
    if (Object.keys(out).length && gui.send({ type: "write", values: out, rest })) {
      Object.assign(drv.sent, qs); drv.sends++;
    }
  }
  // the gauges
  if ($("#view-driver").classList.contains("active")) {
    $("#drv-throttle").textContent = v.throttle.toFixed(2);
    $("#drv-throttle-bar").style.width = `${Math.min(100, 100 * v.throttle / m.throttle.max)}%`;
    $("#drv-brake").textContent = v.brake.toFixed(0);
    $("#drv-brake-bar").style.width = `${Math.min(100, 100 * v.brake / m.brake.max)}%`;
    $("#drv-steer").textContent = v.steer.toFixed(2);
    $("#drv-wheel-g").setAttribute("transform", `rotate(${-v.steer * 180 / Math.PI})`);
    const g = value(m.gear.signal);
    $("#drv-gear").textContent = typeof g === "number" ? (GEARS[g] || String(g)) : "-";
    const sp = value("speed") ?? value("chassis.speed");
    $("#drv-speed").textContent = typeof sp === "number" ? (sp * 3.6).toFixed(1) : "-";
    for (const tr of document.querySelectorAll("#drv-map tbody tr")) {
      const ctl = tr.dataset.control, x = value(m[ctl].signal);
      tr.querySelector(".sent").textContent = ctl in drv.sent ? `${fmt(drv.sent[ctl])} (RTDB ${fmt(x)})` : "-";
    }
  }
}

function shiftGear(delta) {
  const g = drv.gear ?? value(drv.map.gear.signal) ?? 3;
  drv.gear = Math.max(0, Math.min(3, Math.round(g) + delta));
  say(`gear ${GEARS[drv.gear]}`);
}

gui.hooks.frame.push(driverFrame);
gui.hooks.open.push(cat => {
  drv.gear = null; drv.sent = {};
  const missing = Object.entries(drv.map).filter(([, m]) => !(m.signal in gui.index)).map(([c, m]) => `${c} (${m.signal})`);
  $("#drv-enable").title = missing.length ? `not in this system: ${missing.join(", ")}` : "";
});

window.addEventListener("DOMContentLoaded", () => {
  driverRows();
  $("#drv-enable").addEventListener("change", e => {
    drv.enabled = e.target.checked; releaseDriver();
    if (drv.enabled) {
      const missing = Object.entries(drv.map).filter(([, m]) => !(m.signal in gui.index)).map(([c, m]) => `${c}: no signal '${m.signal}'`);
      if (missing.length) say(`driver station: ${missing.join("; ")} in system '${gui.system}' (change the mapping)`, "error");
      e.target.blur();  // the keys go to the car, not the check box
    }
  });
  $("#drv-apply").addEventListener("click", applyDriverMapping);
  $("#drv-defaults").addEventListener("click", () => { drv.map = JSON.parse(JSON.stringify(DRIVER_DEFAULTS)); driverRows(); say("driver mapping: defaults"); });
  window.addEventListener("keydown", e => {
    if (!drv.enabled || typing(e)) return;
    const k = KEYMAP[e.key];
    if (k) { drv.keys.add(k); e.preventDefault(); }
    else if (e.key === "e" || e.key === "E") { if (!e.repeat) shiftGear(+1); e.preventDefault(); }
    else if (e.key === "q" || e.key === "Q") { if (!e.repeat) shiftGear(-1); e.preventDefault(); }
  });
  window.addEventListener("keyup", e => { const k = KEYMAP[e.key]; if (k) drv.keys.delete(k); });
  window.addEventListener("blur", releaseDriver);
  window.addEventListener("gamepadconnected", e => say(`gamepad connected: ${e.gamepad.id}`));
});
