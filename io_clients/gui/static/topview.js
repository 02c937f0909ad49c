// Top view of the vehicle: its pose (x, y, yaw from the chassis outputs) on the road, drawn at
// the browser's frame rate. Between snapshots the pose is interpolated: the view is drawn one
// snapshot interval behind the newest snapshot, between the two snapshots around that moment,
// so each drawn pose lies on the server's path and every new snapshot corrects the view (the
// server is always right). Paused or stopped, the view shows the last snapshot exactly.
"use strict";

const tv = gui.topview = {
  sig: { x: null, y: null, yaw: null }, samples: [], interval: 1 / 30, shown: null, trail: null, drawn: 0,
  lastArrival: null,
};
const CAR = { length: 4.6, width: 1.8 };  // [m], the drawn outline
const ROAD = { half: 3.6, lane: 3.6 };  // a two-lane road along the x axis (y = 0 its centre line)

function pickPoseSignals(cat) {
  const have = n => n in gui.index;
  const first = (...ns) => ns.find(have) || null;
  tv.sig = { x: first("chassis.x", "x"), y: first("chassis.y", "y"), yaw: first("chassis.psi", "psi", "chassis.yaw", "yaw") };
  $("#tv-x").value = tv.sig.x || ""; $("#tv-y").value = tv.sig.y || ""; $("#tv-yaw").value = tv.sig.yaw || "";
  tv.samples = []; tv.shown = null; tv.trail = new Ring(20000);
}

function wrapAngle(a) { return a - 2 * Math.PI * Math.round(a / (2 * Math.PI)); }

function onPoseSnap(msg) {
  if (!tv.sig.x || !tv.sig.y) return;
  const x = num(value(tv.sig.x)), y = num(value(tv.sig.y)), yaw = tv.sig.yaw ? num(value(tv.sig.yaw)) : 0;
  if (x === null || y === null || yaw === null) return;
  const now = performance.now(), last = tv.samples[tv.samples.length - 1];
  if (last && last.tick === msg.tick) { last.state = msg.state; return; }
  if (tv.lastArrival !== null) {  // the snapshot interval, smoothed (how far behind the view is drawn)
    const gap = Math.min(0.25, (now - tv.lastArrival) / 1000);
    tv.interval += 0.1 * (gap - tv.interval);
  }
  tv.lastArrival = now;
  tv.samples.push({ wall: now, tick: msg.tick, time: msg.time, x, y, yaw, state: msg.state });
  if (tv.samples.length > 30) tv.samples.shift();
  tv.trail.push(x, y);
}

// the pose to draw at wall time `now` [ms]
function poseAt(now) {
  const s = tv.samples, n = s.length;
  if (!n) return null;
  const last = s[n - 1];
  if (n === 1 || last.state !== "running") return { x: last.x, y: last.y, yaw: last.yaw, exact: true, tick: last.tick };
  const t = now - 1.2 * tv.interval * 1000;  // one snapshot interval behind (a little more: jitter)
  if (t >= last.wall) return { x: last.x, y: last.y, yaw: last.yaw, exact: true, tick: last.tick };  // hold, never guess ahead
  let i = n - 2;
  while (i > 0 && s[i].wall > t) i--;
  const a = s[i], b = s[i + 1];
  const f = Math.max(0, Math.min(1, (t - a.wall) / Math.max(1e-6, b.wall - a.wall)));
  return { x: a.x + (b.x - a.x) * f, y: a.y + (b.y - a.y) * f, yaw: a.yaw + wrapAngle(b.yaw - a.yaw) * f,
           exact: f === 0 || f === 1, tick: f === 1 ? b.tick : a.tick, f };
}

function drawTopView(ts) {
  if (!$("#view-topview").classList.contains("active")) return;
  const canvas = $("#topview"), ctx = canvas.getContext("2d");
  const dpr = window.devicePixelRatio || 1, W = canvas.clientWidth, H = canvas.clientHeight;
  if (canvas.width !== Math.round(W * dpr) || canvas.height !== Math.round(H * dpr)) {
    canvas.width = Math.round(W * dpr); canvas.height = Math.round(H * dpr);
  }
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  ctx.fillStyle = "#cfe3c2"; ctx.fillRect(0, 0, W, H);  // grass
  const pose = poseAt(performance.now());
  tv.shown = pose; tv.drawn++;
  const widthM = Math.max(5, Number($("#tv-width").value) || 60), k = W / widthM;  // pixels per metre
  const c = pose && $("#tv-follow").checked ? pose : (tv.center || { x: 0, y: 0 });
  if (pose && !tv.center) tv.center = { x: pose.x, y: pose.y };
  const sx = x => W / 2 + (x - c.x) * k, sy = y => H / 2 - (y - c.y) * k;  // y up (x right, y left of x)
  const x0 = c.x - W / 2 / k, x1 = c.x + W / 2 / k, y0 = c.y - H / 2 / k, y1 = c.y + H / 2 / k;
  // the road along the x axis, its lane line and a 10 m grid of distance marks
  if (y0 < ROAD.half && y1 > -ROAD.half) {
    ctx.fillStyle = "#6e7781"; ctx.fillRect(0, sy(ROAD.half), W, ROAD.half * 2 * k);
    ctx.strokeStyle = "#fff"; ctx.lineWidth = 2;
    for (const yy of [ROAD.half - 0.15, -ROAD.half + 0.15]) { ctx.beginPath(); ctx.moveTo(0, sy(yy)); ctx.lineTo(W, sy(yy)); ctx.stroke(); }
    ctx.setLineDash([3 * k, 6 * k]); ctx.lineDashOffset = c.x * k;
    ctx.beginPath(); ctx.moveTo(0, sy(0)); ctx.lineTo(W, sy(0)); ctx.stroke(); ctx.setLineDash([]);
  }
  ctx.strokeStyle = "rgba(0,0,0,0.10)"; ctx.lineWidth = 1; ctx.fillStyle = "#3d444d"; ctx.font = "11px system-ui";
  const step = widthM > 300 ? 100 : widthM > 120 ? 50 : 10;
  for (let gx = Math.ceil(x0 / step) * step; gx <= x1; gx += step) {
    ctx.beginPath(); ctx.moveTo(sx(gx), 0); ctx.lineTo(sx(gx), H); ctx.stroke(); ctx.fillText(`${gx} m`, sx(gx) + 2, H - 4);
  }
  for (let gy = Math.ceil(y0 / step) * step; gy <= y1; gy += step) {
    ctx.beginPath(); ctx.moveTo(0, sy(gy)); ctx.lineTo(W, sy(gy)); ctx.stroke(); ctx.fillText(`y ${gy} m`, 2, sy(gy) - 2);
  }
  // the path driven
  if (tv.trail && tv.trail.len > 1) {
    ctx.strokeStyle = "#0969da"; ctx.lineWidth = 2; ctx.beginPath();
    for (let i = 0; i < tv.trail.len; i++) { const [px, py] = tv.trail.at(i); i ? ctx.lineTo(sx(px), sy(py)) : ctx.moveTo(sx(px), sy(py)); }
    ctx.stroke();
  }
  // the car: body, windscreen at the front, the reference point (x, y)
  if (pose) {
    ctx.save(); ctx.translate(sx(pose.x), sy(pose.y)); ctx.rotate(-pose.yaw);
    const L = CAR.length * k, B = CAR.width * k;
    ctx.fillStyle = "#cf222e"; ctx.strokeStyle = "#1d232a"; ctx.lineWidth = 1.5;
    ctx.beginPath(); ctx.rect(-L / 2, -B / 2, L, B); ctx.fill(); ctx.stroke();
    ctx.fillStyle = "#ddf4ff"; ctx.fillRect(L * 0.12, -B * 0.4, L * 0.16, B * 0.8);
    ctx.fillStyle = "#1d232a"; ctx.beginPath(); ctx.moveTo(L / 2, 0); ctx.lineTo(L / 2 - Math.min(L, B) * 0.35, -B * 0.25);
    ctx.lineTo(L / 2 - Math.min(L, B) * 0.35, B * 0.25); ctx.closePath(); ctx.fill();
    ctx.restore();
    ctx.fillStyle = "#1d232a"; ctx.beginPath(); ctx.arc(sx(pose.x), sy(pose.y), 2.5, 0, 2 * Math.PI); ctx.fill();
  }
  // scale bar and the pose
  ctx.fillStyle = "#1d232a"; ctx.fillRect(10, 10, 10 * k, 3); ctx.fillText("10 m", 12, 26);
  if (pose) {
    $("#tv-info").textContent = `x = ${pose.x.toFixed(2)} m, y = ${pose.y.toFixed(2)} m, yaw = ${(pose.yaw * 180 / Math.PI).toFixed(1)} deg` +
      ` (${pose.exact ? "snapshot" : "interpolated"} ${pose.tick}; updates every ${(tv.interval * 1000).toFixed(0)} ms)`;
  } else $("#tv-info").textContent = tv.sig.x ? "waiting for the pose" : "choose the x, y and yaw signals";
}

gui.hooks.open.push(pickPoseSignals);
gui.hooks.snap.push(onPoseSnap);
gui.hooks.frame.push(drawTopView);

window.addEventListener("DOMContentLoaded", () => {
  $("#tv-set").addEventListener("click", () => {
    const want = { x: $("#tv-x").value.trim(), y: $("#tv-y").value.trim(), yaw: $("#tv-yaw").value.trim() };
    const bad = Object.entries(want).filter(([k, n]) => (n || k !== "yaw") && !(n in gui.index)).map(([k, n]) => `${k}: no signal '${n}'`);
    if (bad.length) { say(`top view: ${bad.join("; ")} in system '${gui.system}'`, "error"); return; }
    tv.sig = { x: want.x, y: want.y, yaw: want.yaw || null }; tv.samples = []; tv.trail.clear(); say("top view: signals set");
  });
  $("#tv-clear").addEventListener("click", () => tv.trail && tv.trail.clear());
});
