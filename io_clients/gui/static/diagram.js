// The live system diagram: the SSP's components and connections from the catalog (each
// signal's driven_by), laid out in columns along the signal flow, with live values on the
// connections and the components coloured by a chosen variable.
//
// Layout: the system's inputs on the left, its outputs on the right; the components in
// between are ordered so that the fewest links run backwards (every order is tried up to 7
// components, a depth-first order beyond), put in columns by the longest forward path, and
// sorted in a column by where their neighbours are. Forward connections run right, feedback
// ones below the boxes. Each connection's label goes to the first free place near its curve
// (no label covers a box or another label); the drawing grows until every label fits.
"use strict";

const SVG = "http://www.w3.org/2000/svg";
const SYS_IN = "(system inputs)", SYS_OUT = "(system outputs)";
function svg(tag, attrs = {}, text) {
  const e = document.createElementNS(SVG, tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (text !== undefined) e.textContent = text;
  return e;
}

function diagramModel(cat) {
  const comps = cat.components.map(c => c.name), known = new Set(comps);
  const byName = Object.fromEntries(cat.signals.map(s => [s.name, s]));
  const edges = new Map();  // "src>dst" -> {src, dst, links: [{from, to}]}
  const used = new Set(comps);
  for (const s of cat.signals) {
    if (!s.driven_by || !byName[s.driven_by]) continue;
    const from = byName[s.driven_by];
    const src = known.has(from.owner) ? from.owner : SYS_IN, dst = known.has(s.owner) ? s.owner : SYS_OUT;
    if (src === SYS_IN && dst === SYS_OUT) continue;
    used.add(src); used.add(dst);
    const key = src + ">" + dst;
    if (!edges.has(key)) edges.set(key, { src, dst, links: [] });
    edges.get(key).links.push({ from: s.driven_by, to: s.name });
  }
  const es = [...edges.values()];
  // the order of the components: fewest links drawn backwards
  const weight = {};
  for (const e of es) if (known.has(e.src) && known.has(e.dst) && e.src !== e.dst) weight[e.src + ">" + e.dst] = e.links.length;
  // cost of an order: [links drawn backwards, columns it needs, backward links weighted by their signals]
  const cost = order => {
    let back = 0, heavy = 0; const col = {};
    for (let i = 0; i < order.length; i++) {
      col[order[i]] = 0;
      for (let j = 0; j < i; j++) {
        const w = weight[order[i] + ">" + order[j]] || 0; back += w > 0; heavy += w;
        if (weight[order[j] + ">" + order[i]]) col[order[i]] = Math.max(col[order[i]], col[order[j]] + 1);
      }
    }
    return [back, Math.max(0, ...Object.values(col)), heavy];
  };
  const less = (a, b) => a[0] - b[0] || a[1] - b[1] || a[2] - b[2];
  let best = comps.slice();
  if (comps.length <= 7) {
    let bestCost = cost(best);
    const perm = (rest, acc) => {
      if (!rest.length) { const c = cost(acc); if (less(c, bestCost) < 0) { bestCost = c; best = acc.slice(); } return; }
      for (let i = 0; i < rest.length; i++) perm([...rest.slice(0, i), ...rest.slice(i + 1)], [...acc, rest[i]]);
    };
    perm(comps, []);
  }
  const rank = Object.fromEntries(best.map((n, i) => [n, i]));
  rank[SYS_IN] = -1; rank[SYS_OUT] = comps.length;
  const nodes = [SYS_IN, ...best, SYS_OUT].filter(n => used.has(n));
  // columns: the longest path along the forward links
  const layer = {};
  for (const n of nodes) layer[n] = 0;
  for (const n of nodes) for (const e of es) if (e.src === n && rank[e.dst] > rank[n]) layer[e.dst] = Math.max(layer[e.dst], layer[n] + 1);
  if (used.has(SYS_OUT)) layer[SYS_OUT] = Math.max(...nodes.filter(n => n !== SYS_OUT).map(n => layer[n] + 1));
  for (const e of es) e.forward = rank[e.dst] > rank[e.src] && layer[e.dst] > layer[e.src];
  return { nodes, edges: es, layer, rank };
}

function rectsOverlap(a, b, pad = 4) {
  return a.x < b.x + b.w + pad && b.x < a.x + a.w + pad && a.y < b.y + b.h + pad && b.y < a.y + a.h + pad;
}

function bezierAt(p, t) {  // p: [[x0,y0],[x1,y1],[x2,y2],[x3,y3]]
  const u = 1 - t, a = u * u * u, b = 3 * u * u * t, c = 3 * u * t * t, d = t * t * t;
  return [a * p[0][0] + b * p[1][0] + c * p[2][0] + d * p[3][0], a * p[0][1] + b * p[1][1] + c * p[2][1] + d * p[3][1]];
}

function layoutDiagram(m, extraH) {
  const W = 180, H = 78, GAPX = 230, GAPY = 120, MARGIN = 30, LANE = 9;
  const cols = {};
  for (const n of m.nodes) (cols[m.layer[n]] = cols[m.layer[n]] || []).push(n);
  const ncol = Math.max(...Object.keys(cols).map(Number)) + 1;
  const rows = Math.max(...Object.values(cols).map(c => c.length));
  // within a column, by the mean row of the neighbours placed before it (one sweep)
  const row = {};
  for (let c = 0; c < ncol; c++) {
    const col = cols[c] || [];
    const bary = n => {
      const ys = m.edges.filter(e => (e.dst === n && e.src in row) || (e.src === n && e.dst in row)).map(e => row[e.dst === n ? e.src : e.dst]);
      return ys.length ? ys.reduce((a, b) => a + b, 0) / ys.length : m.rank[n];
    };
    col.sort((a, b) => bary(a) - bary(b) || m.rank[a] - m.rank[b]);
    col.forEach((n, i) => { row[n] = i + (rows - col.length) / 2; });
  }
  // the links that cannot go straight into the next column run in lanes above or below all boxes
  const adjacent = e => e.forward && m.layer[e.dst] === m.layer[e.src] + 1;
  const routed = m.edges.filter(e => e.src !== e.dst && !adjacent(e));
  const over = routed.filter(e => e.forward), under = routed.filter(e => !e.forward);
  const top = MARGIN + over.length * LANE + 20;
  const LEFT = MARGIN + (routed.some(e => m.layer[e.dst] === 0) ? 80 : 0);  // a track left of the first column
  const VW = LEFT + MARGIN + ncol * W + (ncol - 1) * GAPX;
  const boxesBottom = top + rows * H + (rows - 1) * GAPY;
  const VH = boxesBottom + 20 + under.length * LANE + MARGIN + extraH;
  const place = {};
  for (const n of m.nodes) place[n] = { x: LEFT + m.layer[n] * (W + GAPX), y: top + row[n] * (H + GAPY), w: W, h: H };
  const colLeft = c => LEFT + c * (W + GAPX);
  // each routed link's own lane and its own vertical track in the gaps it passes
  over.forEach((e, k) => { e.lane = top - 20 - k * LANE; });
  under.forEach((e, k) => { e.lane = boxesBottom + 20 + k * LANE; });
  const tracks = {};  // gap index (right of column c) -> links using it
  const track = (gap, e, end) => { (tracks[gap] = tracks[gap] || []).push({ e, end }); };
  for (const e of routed) { track(m.layer[e.src], e, "out"); track(m.layer[e.dst] - 1, e, "in"); }
  for (const [gap, list] of Object.entries(tracks)) {
    const room = Number(gap) < 0 ? 60 : GAPX - 48;
    const x0 = Number(gap) < 0 ? MARGIN : colLeft(Number(gap)) + W + 24, step = Math.min(LANE, room / Math.max(1, list.length));
    list.forEach((t, k) => { t.e[t.end === "out" ? "xOut" : "xIn"] = x0 + k * step; });
  }
  // ports: links leave a box's right side and enter its left, spread by where the other end is
  const ports = {};
  for (const n of m.nodes) ports[n] = { right: [], left: [] };
  for (const e of m.edges) {
    if (e.src === e.dst) continue;
    const far = e2 => (e2.lane !== undefined ? e2.lane : null);
    ports[e.src].right.push({ key: far(e) ?? place[e.dst].y, set: v => { e.y1 = v; } });
    ports[e.dst].left.push({ key: far(e) ?? place[e.src].y, set: v => { e.y2 = v; } });
  }
  for (const n of m.nodes) for (const side of ["right", "left"]) {
    const list = ports[n][side].sort((a, b) => a.key - b.key), p = place[n];
    list.forEach((it, i) => it.set(p.y + p.h * (i + 1) / (list.length + 1)));
  }
  for (const e of m.edges) {
    const a = place[e.src], b = place[e.dst];
    if (e.src === e.dst) {
      e.pts = [[a.x + W * 0.3, a.y], [a.x + W * 0.3, a.y - 30], [a.x + W * 0.7, a.y - 30], [a.x + W * 0.7, a.y - 4]];
    } else if (adjacent(e)) {  // straight across the gap: a smooth curve
      const x1 = a.x + W, x2 = b.x - 4, dx = (x2 - x1) * 0.5, c = [[x1, e.y1], [x1 + dx, e.y1], [x2 - dx, e.y2], [x2, e.y2]];
      e.curve = c;
      e.pts = Array.from({ length: 21 }, (_, i) => bezierAt(c, i / 20));
    } else {  // out to its track, along its lane, down its track, in from the left
      const xin = e.xIn, xout = e.xOut;
      e.pts = [[a.x + W, e.y1], [xout, e.y1], [xout, e.lane], [xin, e.lane], [xin, e.y2], [b.x - 4, e.y2]];
    }
  }
  return { place, VW, VH, W, H };
}

// the point at fraction t of a polyline's length
function along(pts, t) {
  const seg = [];
  let total = 0;
  for (let i = 1; i < pts.length; i++) { const d = Math.hypot(pts[i][0] - pts[i - 1][0], pts[i][1] - pts[i - 1][1]); seg.push(d); total += d; }
  let goal = t * total;
  for (let i = 0; i < seg.length; i++) {
    if (goal <= seg[i] || i === seg.length - 1) {
      const f = seg[i] ? Math.min(1, goal / seg[i]) : 0;
      return [pts[i][0] + (pts[i + 1][0] - pts[i][0]) * f, pts[i][1] + (pts[i + 1][1] - pts[i][1]) * f];
    }
    goal -= seg[i];
  }
  return pts[0];
}

function labelLines(e) {
  const shown = e.links.slice(0, 3), more = e.links.length - shown.length;
  return { shown, more, n: shown.length + (more > 0 ? 1 : 0),
           w: Math.max(...shown.map(l => l.to.slice(l.to.indexOf(".") + 1).length + 12), more > 0 ? 8 : 0) * 6.8 + 12 };
}

// labels placed greedily, each at the first free spot near its curve; null if one does not fit
function placeLabels(m, L) {
  const taken = m.nodes.map(n => L.place[n]);
  const out = [];
  const inside = r => r.x >= 2 && r.y >= 2 && r.x + r.w <= L.VW - 2 && r.y + r.h <= L.VH - 2;
  const free = r => inside(r) && !taken.some(t => rectsOverlap(r, t));
  // the busiest connections first: they have the fewest good places
  const order = m.edges.slice().sort((a, b) => b.links.length - a.links.length);
  for (const e of order) {
    const ll = labelLines(e), h = ll.n * 14 + 4;
    const mk = ([x, y]) => ({ x: x - ll.w / 2, y: y - h / 2, w: ll.w, h });
    let spot = null, anchor = along(e.pts, 0.5);
    for (const t of [0.5, 0.4, 0.6, 0.3, 0.7, 0.25, 0.75, 0.2, 0.8, 0.15, 0.85]) {
      const p = along(e.pts, t);
      for (const dy of [0, -h / 2 - 3, h / 2 + 3, -h - 6, h + 6]) {
        const r = mk([p[0], p[1] + dy]);
        if (free(r)) { spot = r; anchor = p; break; }
      }
      if (spot) break;
    }
    if (!spot) {  // the nearest free place anywhere, with a leader line
      let bestD = Infinity;
      for (let y = 4; y + h < L.VH; y += 8) for (let x = 4; x + ll.w < L.VW; x += 12) {
        const r = { x, y, w: ll.w, h }, d = Math.hypot(x + ll.w / 2 - anchor[0], y + h / 2 - anchor[1]);
        if (d < bestD && free(r)) { bestD = d; spot = r; }
      }
      if (!spot) return null;
      spot.leader = true;
    }
    taken.push(spot);
    out.push({ e, ll, rect: spot, anchor });
  }
  return out;
}

function buildDiagram() {
  const cat = gui.catalog, root = $("#diagram");
  root.innerHTML = "";
  const m = diagramModel(cat);
  let L = null, labels = null;
  for (let extra = 0; extra <= 600 && !labels; extra += 100) { L = layoutDiagram(m, extra); labels = placeLabels(m, L); }
  labels = labels || [];
  const { place, VW, VH, W, H } = L;
  root.setAttribute("viewBox", `0 0 ${VW} ${VH}`);
  root.style.height = `${Math.min(900, Math.max(360, VH * Math.min(1, (root.clientWidth || 1300) / VW)))}px`;
  const defs = svg("defs"); const mk = svg("marker", { id: "arrow", viewBox: "0 0 10 10", refX: 10, refY: 5, markerWidth: 7, markerHeight: 7, orient: "auto-start-reverse" });
  mk.append(svg("path", { d: "M 0 0 L 10 5 L 0 10 z", fill: "#57606a" })); defs.append(mk); root.append(defs);
  gui.diagram = { boxes: {}, labels: [], model: m };
  const edgeLayer = svg("g"), labelLayer = svg("g"), boxLayer = svg("g");
  root.append(edgeLayer, boxLayer, labelLayer);
  for (const e of m.edges) {
    const c = e.curve, p = e.pts;
    const g = svg("g", { class: "edge" + (e.forward ? "" : " feedback"), "data-src": e.src, "data-dst": e.dst });
    const d = c ? `M ${c[0][0]} ${c[0][1]} C ${c[1][0]} ${c[1][1]}, ${c[2][0]} ${c[2][1]}, ${c[3][0]} ${c[3][1]}`
      : e.src === e.dst ? `M ${p[0][0]} ${p[0][1]} C ${p[1][0]} ${p[1][1]}, ${p[2][0]} ${p[2][1]}, ${p[3][0]} ${p[3][1]}`
      : "M " + p.map(q => `${q[0]} ${q[1]}`).join(" L ");
    g.append(svg("path", { d, "marker-end": "url(#arrow)" }));
    edgeLayer.append(g);
  }
  for (const { e, ll, rect, anchor } of labels) {
    const lg = svg("g", { class: "edge", "data-src": e.src, "data-dst": e.dst });
    if (rect.leader) lg.append(svg("line", { x1: anchor[0], y1: anchor[1], x2: rect.x + rect.w / 2, y2: rect.y + rect.h / 2, class: "leader" }));
    lg.append(svg("rect", { x: rect.x, y: rect.y, width: rect.w, height: rect.h, fill: "#ffffffe0", rx: 3, class: "label-bg" }));
    const cx = rect.x + rect.w / 2;
    ll.shown.forEach((l, i) => {
      const t = svg("text", { x: cx, y: rect.y + 13 + i * 14, "text-anchor": "middle", "data-link": l.to });
      t.append(document.createTextNode(""), svg("title", {}, `${l.from} -> ${l.to}`));  // the value, then the tooltip
      lg.append(t); gui.diagram.labels.push({ t, link: l });
    });
    if (ll.more > 0) {
      const t = svg("text", { x: cx, y: rect.y + 13 + ll.shown.length * 14, "text-anchor": "middle" }, `+${ll.more} more`);
      t.append(svg("title", {}, e.links.slice(3).map(l => `${l.from} -> ${l.to}`).join("\n")));
      lg.append(t);
    }
    labelLayer.append(lg);
  }
  for (const n of m.nodes) {
    const p = place[n], comp = cat.components.find(c => c.name === n);
    const g = svg("g", { class: "box", "data-component": n, transform: `translate(${p.x},${p.y})` });
    const rect = svg("rect", { width: W, height: H, fill: comp ? "#ddf4ff" : "#f6f8fa" });
    g.append(rect, svg("text", { x: 10, y: 18, class: "title" }, n));
    g.append(svg("text", { x: 10, y: 34 }, comp ? `${comp.fmu || comp.model_name}  FMI ${comp.fmi_version}` : "system connectors"));
    if (comp) g.append(svg("text", { x: 10, y: 49 }, `rate ${comp.rate} (${fmt(comp.rate * cat.base_step)} s)`));
    const v = svg("text", { x: 10, y: 66, class: "color-value" }, "");
    g.append(v);
    boxLayer.append(g);
    gui.diagram.boxes[n] = { rect, v, comp: !!comp };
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
    t.firstChild.nodeValue = `${short} = ${fmt(value(link.to))}`;
    t.classList.toggle("forced", forced(link.to) || forced(link.from));
  }
  const v = $("#color-by").value, vals = {};
  for (const n of Object.keys(gui.diagram.boxes)) { const x = num(value(`${n}.${v}`)); if (v && x !== null) vals[n] = x; }
  const xs = Object.values(vals), lo = Math.min(...xs), hi = Math.max(...xs);
  for (const [n, b] of Object.entries(gui.diagram.boxes)) {
    if (n in vals) {
      b.rect.setAttribute("fill", heat(hi > lo ? (vals[n] - lo) / (hi - lo) : 0.5));
      b.v.textContent = `${v} = ${fmt(vals[n])}${forced(`${n}.${v}`) ? " (forced)" : ""}`;
    } else { b.rect.setAttribute("fill", v ? "#eaeef2" : (b.comp ? "#ddf4ff" : "#f6f8fa")); b.v.textContent = ""; }
  }
  $("#color-scale").textContent = xs.length ? `blue ${fmt(lo)} .. red ${fmt(hi)}` : (v ? "no component has it" : "");
}
