// The formation view: draws what the server sends (see orchestrator/src/view/scene.rs): the
// formation on a <canvas> (a few robots as canvas paths; a swarm of thousands written into the
// canvas's pixels, not an element per robot), the error charts as SVG.
// Replay: /api/meta, /api/frames (every `stride` ticks), /api/frame?tick=N (one tick exactly),
// played, paused, sought and sped up here. Live: /api/stream (server-sent events, newest frame).
// A snapshot is by columns (id, x, y, theta, leader, slot: one entry per robot); with more
// than 16 followers it has only their errors' spread (median, 5 and 95 %, worst), not each
// follower's errors, and the charts draw that.
// URL parameters: tick=N|last (show that tick), paused=1, speed=X (replay), steady=1 (the charts'
// steady state), hold=MS (for a headless browser's --dump-dom or --screenshot: the page loads
// its data synchronously, so that its load event comes after its first drawing, and holds the
// load event back MS ms more), timing=1 and redraw=N (below).
// For tests and timing, the page exposes on <body>: data-draw-ms (the last drawing, world and
// charts), data-draw-ms-mean, -min, -max, data-draws, data-world-ms, data-charts-ms,
// data-open-ms (the first drawing's end, ms since the page's navigation); on the canvas:
// data-robots-drawn, data-trail-points, data-drawing (paths or pixels); and, for at most
// LIST_MAX robots, each robot as an <li class="robot"> of the hidden #robot-list (its pose,
// leader, slot, the colour its body is filled with, and when it was first drawn).
"use strict";

const NS = "http://www.w3.org/2000/svg";
const W = 800, H = 600, PAD = 36;
const LIVE_TRAIL = 3000;     // points kept per robot in live mode ...
const LIVE_POINTS = 300000;  // ... and over all robots (a swarm's trails are shorter)
const LIVE_WINDOW = 30;      // s of errors shown in live mode
const TRAIL_POINTS = 40000;  // most trail points drawn in one frame, over all robots
const FEW = 16;              // up to this many robots, each is drawn at full size with its id
const PATHS_MAX = 200;       // up to this many, as canvas paths; beyond, into the pixels
const LIST_MAX = 64;         // most robots listed in #robot-list

const params = new URLSearchParams(location.search);
// timing=1: each drawing waits for the canvas's pixels (a read of one), so that data-draw-ms
// counts the rasterising too, not only the drawing calls.
const TIMING = params.get("timing") === "1";
// redraw=N (with timing): the first frame drawn N times more, for data-draw-ms-min and -mean.
const REDRAW = Math.min(1000, Math.max(0, Number(params.get("redraw")) || 0));
if (params.has("hold")) {
  // An image that arrives late holds back the load event (see server.rs, /api/hold).
  const img = document.createElement("img");
  img.src = "/api/hold?ms=" + encodeURIComponent(params.get("hold"));
  img.alt = "";
  img.style.display = "none";
  document.body.appendChild(img);
}

const $ = (id) => document.getElementById(id);
// The robots' colours come from the server (/api/meta's palette): the figures' colours, defined
// once in orchestrator/src/palette.rs.
const color = (id) => state.meta.palette[id % state.meta.palette.length];
const el = (tag, attrs, parent) => {
  const e = document.createElementNS(NS, tag);
  for (const k in attrs) e.setAttribute(k, attrs[k]);
  if (parent) parent.appendChild(e);
  return e;
};
const fmt = (v, d) => (v === null || v === undefined || !isFinite(v)) ? "–" : v.toFixed(d);

const state = {
  meta: null,
  frames: [],          // replay: the playback frames
  index: 0,            // replay: the current frame
  simT: 0,             // replay: the current time, s
  shown: null,         // the frame on screen
  playing: false,
  speed: 1,
  bounds: null,
  trails: new Map(),   // robot id -> {t: [], x: [], y: []}
  refTrail: [],        // live: the reference path so far
  errors: new Map(),   // robot id -> {sep: [[t, v]], bearing: [[t, v]]} (at most 16 followers)
  spread: [],          // [[t, {followers, sep, bearing}]]: the followers' spread at each frame
  aggregate: false,    // whether the charts show the spread (more than 16 followers)
  seen: new Map(),     // robot id -> Date.now() when first on screen
  firstTick: null,
  received: 0,
  draws: { n: 0, sum: 0, max: 0, min: Infinity },
};

// ---- the world view ----

const canvas = $("world");
// Read and written pixel by pixel for a swarm: kept in memory, not on a GPU.
const ctx = canvas.getContext("2d", { willReadFrequently: true });

// The box of the points given to `add`.
function extent() {
  const e = { minx: Infinity, maxx: -Infinity, miny: Infinity, maxy: -Infinity };
  e.add = (x, y) => {
    if (!isFinite(x) || !isFinite(y)) return;
    if (x < e.minx) e.minx = x; if (x > e.maxx) e.maxx = x;
    if (y < e.miny) e.miny = y; if (y > e.maxy) e.maxy = y;
  };
  return e;
}
function fitBounds(e) {
  let { minx, maxx, miny, maxy } = e;
  if (!isFinite(minx)) { minx = -5; maxx = 5; miny = -5; maxy = 5; }
  const span = Math.max(maxx - minx, maxy - miny, 4);
  const cx = (minx + maxx) / 2, cy = (miny + maxy) / 2;
  const k = Math.min((W - 2 * PAD) / Math.max(maxx - minx, span * 0.25),
                     (H - 2 * PAD) / Math.max(maxy - miny, span * 0.25));
  return { cx, cy, k };
}
const px = (x) => W / 2 + (x - state.bounds.cx) * state.bounds.k;
const py = (y) => H / 2 - (y - state.bounds.cy) * state.bounds.k;

// The canvas at the size it is shown (device pixels), cleared and drawn in the W x H units the
// world is laid out in, centred and scaled to fit (as an SVG viewBox with "xMidYMid meet").
// Returns that transform: a device pixel is (u * k + x0, u * k + y0) of a drawing unit u.
function fitCanvas() {
  const dpr = window.devicePixelRatio || 1;
  const w = Math.max(1, canvas.clientWidth), h = Math.max(1, canvas.clientHeight);
  const cw = Math.round(w * dpr), ch = Math.round(h * dpr);
  if (canvas.width !== cw || canvas.height !== ch) { canvas.width = cw; canvas.height = ch; }
  const s = Math.min(w / W, h / H);
  const t = { k: s * dpr, x0: (w - W * s) / 2 * dpr, y0: (h - H * s) / 2 * dpr };
  ctx.setTransform(1, 0, 0, 1, 0, 0);
  ctx.fillStyle = "#fff";
  ctx.fillRect(0, 0, cw, ch);
  ctx.setTransform(t.k, 0, 0, t.k, t.x0, t.y0);
  return t;
}

function gridStep() {
  const target = 80 / state.bounds.k; // about 80 px between lines
  const p = Math.pow(10, Math.floor(Math.log10(target)));
  return [1, 2, 5, 10].map((m) => m * p).find((s) => s >= target) || p * 10;
}

function drawGrid() {
  const b = state.bounds, step = gridStep();
  const x0 = b.cx - W / 2 / b.k, x1 = b.cx + W / 2 / b.k;
  const y0 = b.cy - H / 2 / b.k, y1 = b.cy + H / 2 / b.k;
  ctx.beginPath();
  for (let x = Math.ceil(x0 / step) * step; x <= x1; x += step) { ctx.moveTo(px(x), 0); ctx.lineTo(px(x), H); }
  for (let y = Math.ceil(y0 / step) * step; y <= y1; y += step) { ctx.moveTo(0, py(y)); ctx.lineTo(W, py(y)); }
  ctx.strokeStyle = "#eceef2"; ctx.lineWidth = 1; ctx.setLineDash([]);
  ctx.stroke();
  $("scale").textContent = "grid " + +step.toPrecision(3) + " m";
}

// The trails to draw, to the shown time (live: of the robots on screen): [id, trail, points],
// and every how many points one is drawn, TRAIL_POINTS in all.
function trailsShown(f, upToT) {
  const live = upToT === undefined, inFrame = live ? new Set(f.id) : null;
  const shown = [];
  let total = 0;
  for (const [id, tr] of state.trails) {
    if (live && !inFrame.has(id)) continue;
    const k = live ? tr.t.length : upper(tr.t, upToT);
    if (k >= 2) { shown.push([id, tr, k]); total += k; }
  }
  return { shown, every: Math.max(1, Math.ceil(total / TRAIL_POINTS)) };
}

// Index of each robot id in frame `f`'s columns (the ids 0, 1, 2, ... in order: the id itself).
function indexOf(f) {
  const n = f.id.length;
  let inOrder = true;
  for (let i = 0; i < n && inOrder; i++) inOrder = f.id[i] === i;
  if (inOrder) return (id) => (id < n ? id : undefined);
  const at = new Map();
  for (let i = 0; i < n; i++) at.set(f.id[i], i);
  return (id) => at.get(id);
}

function drawWorld(f, upToT) {
  const device = fitCanvas();
  drawGrid();
  const n = f.id.length;
  for (const id of f.id) if (!state.seen.has(id)) state.seen.set(id, Date.now());
  const trails = trailsShown(f, upToT);
  const drawn = n <= PATHS_MAX ? drawFew(f, trails, device) : drawSwarm(f, trails, device);
  if (f.reference) {
    // Hollow, a little larger than a robot (the leader sits on it); named in the legend, not
    // beside it, where a label would cover the robots around it.
    const [x, y, th] = f.reference, sc = Math.max(drawn.scale, 0.5);
    const c = Math.cos(th) * sc, sn = Math.sin(th) * sc, X = px(x), Y = py(y);
    ctx.beginPath();
    ctx.moveTo(X + 22 * c, Y - 22 * sn);
    ctx.lineTo(X - 13 * c + 13 * sn, Y + 13 * sn + 13 * c);
    ctx.lineTo(X - 13 * c - 13 * sn, Y + 13 * sn - 13 * c);
    ctx.closePath();
    ctx.strokeStyle = "#1d2330"; ctx.lineWidth = 2; ctx.setLineDash([4, 2]);
    ctx.stroke(); ctx.setLineDash([]);
    canvas.dataset.refX = x; canvas.dataset.refY = y; canvas.dataset.refTheta = th;
  }
  if (TIMING) ctx.getImageData(0, 0, 1, 1);
  canvas.dataset.robotsDrawn = n;
  canvas.dataset.trailPoints = drawn.trailPoints;
  canvas.dataset.drawing = n <= PATHS_MAX ? "paths" : "pixels";
  listRobots(f);
}

// The reference path (replay: the whole run's; live: so far), dashed.
function drawReferencePath() {
  const refPts = state.meta.mode === "replay" ? state.meta.reference : state.refTrail;
  if (refPts.length < 2) return;
  ctx.beginPath();
  ctx.moveTo(px(refPts[0][0]), py(refPts[0][1]));
  for (const p of refPts) ctx.lineTo(px(p[0]), py(p[1]));
  ctx.strokeStyle = "#5a6478"; ctx.lineWidth = 1.5; ctx.setLineDash([6, 4]);
  ctx.stroke(); ctx.setLineDash([]);
}

// One Path2D per palette colour.
function byColour() { return state.meta.palette.map(() => new Path2D()); }
function strokeEach(paths, width, alpha, dash) {
  ctx.lineWidth = width; ctx.globalAlpha = alpha; ctx.setLineDash(dash);
  paths.forEach((p, c) => { ctx.strokeStyle = state.meta.palette[c]; ctx.stroke(p); });
  ctx.globalAlpha = 1; ctx.setLineDash([]);
}

// The body's size of a swarm: about its size in the plane (2.5 d long), between an eighth of
// and the full size of a few robots' bodies.
const swarmScale = () => Math.min(1, Math.max(0.12, 2.5 * state.meta.front_offset * state.bounds.k / 31));

// Up to PATHS_MAX robots, as canvas paths: each with its trail, its link to its leader, its
// slot (a dashed circle where its front point belongs, and a line to it) and its body; up to FEW
// robots at full size with their ids, more at swarmScale's with hairlines.
function drawFew(f, trails, device) {
  const n = f.id.length, P = state.meta.palette.length, at = indexOf(f), d = state.meta.front_offset;
  const few = n <= FEW, scale = few ? 1 : swarmScale(), hair = 0.9 / device.k, ring = 6 * Math.max(scale, 0.4);
  const paths = byColour();
  let trailPoints = 0;
  for (const [id, tr, k] of trails.shown) {
    const p = paths[id % P];
    p.moveTo(px(tr.x[0]), py(tr.y[0]));
    for (let j = trails.every; j < k - 1; j += trails.every) p.lineTo(px(tr.x[j]), py(tr.y[j]));
    p.lineTo(px(tr.x[k - 1]), py(tr.y[k - 1]));
    trailPoints += Math.ceil((k - 1) / trails.every) + 1;
  }
  strokeEach(paths, few ? 1.6 : hair, 0.55, []);
  drawReferencePath();
  const links = new Path2D(), slotLines = byColour(), slotRings = byColour();
  for (let i = 0; i < n; i++) {
    const id = f.id[i], x = px(f.x[i]), y = py(f.y[i]);
    const l = f.leader[i] === null ? undefined : at(f.leader[i]);
    if (l !== undefined) { links.moveTo(px(f.x[l]), py(f.y[l])); links.lineTo(x, y); }
    const s = f.slot[i];
    if (s) {
      const sx = px(s[0]), sy = py(s[1]);
      slotLines[id % P].moveTo(px(f.x[i] + d * Math.cos(f.theta[i])), py(f.y[i] + d * Math.sin(f.theta[i])));
      slotLines[id % P].lineTo(sx, sy);
      slotRings[id % P].moveTo(sx + ring, sy);
      slotRings[id % P].arc(sx, sy, ring, 0, 2 * Math.PI);
    }
  }
  ctx.strokeStyle = "#444"; ctx.lineWidth = few ? 1 : hair; ctx.globalAlpha = 0.7; ctx.setLineDash([3, 3]);
  ctx.stroke(links);
  ctx.globalAlpha = 1; ctx.setLineDash([]);
  strokeEach(slotLines, few ? 1 : hair, 0.6, []);
  strokeEach(slotRings, few ? 1.5 : hair, 1, [2, 2]);
  // Each body the outline (19, 0), (-12, 12), (-7, 0), (-12, -12) ahead along its heading (the
  // y axis up), in its colour, and its id beside it.
  const bodies = byColour();
  for (let i = 0; i < n; i++) {
    const p = bodies[f.id[i] % P], x = px(f.x[i]), y = py(f.y[i]);
    const c = Math.cos(f.theta[i]) * scale, sn = Math.sin(f.theta[i]) * scale;
    p.moveTo(x + 19 * c, y - 19 * sn);
    p.lineTo(x - 12 * c + 12 * sn, y + 12 * sn + 12 * c);
    p.lineTo(x - 7 * c, y + 7 * sn);
    p.lineTo(x - 12 * c - 12 * sn, y + 12 * sn - 12 * c);
    p.closePath();
  }
  ctx.lineWidth = few ? 1 : hair; ctx.strokeStyle = "#1d2330";
  bodies.forEach((p, c) => { ctx.fillStyle = state.meta.palette[c]; ctx.fill(p); ctx.stroke(p); });
  if (!few) return { scale, trailPoints };
  ctx.font = "600 14px system-ui, 'DejaVu Sans', sans-serif";
  ctx.lineWidth = 3; ctx.strokeStyle = "#fff"; ctx.fillStyle = "#1d2330"; ctx.lineJoin = "round";
  for (let i = 0; i < n; i++) {
    const x = px(f.x[i]) + 13, y = py(f.y[i]) - 13;
    ctx.strokeText(String(f.id[i]), x, y);
    ctx.fillText(String(f.id[i]), x, y);
  }
  ctx.lineJoin = "miter";
  return { scale: 1, trailPoints };
}

// A swarm, written into the canvas's pixels (a path call costs a microsecond or two, and a
// swarm is tens of thousands: these loops are many times faster): the same trails, links,
// slots and bodies as drawFew's, one pixel wide and without anti-aliasing, the bodies at
// swarmScale's size.
function drawSwarm(f, trails, device) {
  const n = f.id.length, P = state.meta.palette.length, at = indexOf(f), d = state.meta.front_offset;
  drawReferencePath();
  const cw = canvas.width, ch = canvas.height;
  const img = ctx.getImageData(0, 0, cw, ch), buf = new Uint32Array(img.data.buffer);
  const rgb = state.meta.palette.map((c) => [parseInt(c.slice(1, 3), 16), parseInt(c.slice(3, 5), 16), parseInt(c.slice(5, 7), 16)]);
  // World to device pixels.
  const K = state.bounds.k * device.k;
  const X0 = (W / 2 - state.bounds.cx * state.bounds.k) * device.k + device.x0;
  const Y0 = (H / 2 + state.bounds.cy * state.bounds.k) * device.k + device.y0;
  const put = (x, y, r, g, b, a) => {
    if (!(x >= 0 && y >= 0 && x < cw && y < ch)) return;
    const i = y * cw + x, c = buf[i];
    const cr = c & 255, cg = (c >>> 8) & 255, cb = (c >>> 16) & 255;
    buf[i] = 0xff000000 | (((cb + (b - cb) * a) | 0) << 16) | (((cg + (g - cg) * a) | 0) << 8) | ((cr + (r - cr) * a) | 0);
  };
  // A line of pixels from (x0, y0) to (x1, y1), without its last pixel (the next segment's
  // first); dashed: `dash` pixels on, `dash` off.
  const line = (x0, y0, x1, y1, [r, g, b], a, dash) => {
    const dx = x1 - x0, dy = y1 - y0, steps = Math.ceil(Math.max(Math.abs(dx), Math.abs(dy)));
    if (!(steps < 4 * (cw + ch))) return;
    const inv = steps > 0 ? 1 / steps : 0;
    for (let s = 0; s < Math.max(steps, 1); s++) {
      if (dash && Math.floor(s / dash) % 2 === 1) continue;
      put(Math.floor(x0 + dx * s * inv), Math.floor(y0 + dy * s * inv), r, g, b, a);
    }
  };
  let trailPoints = 0;
  for (const [id, tr, k] of trails.shown) {
    const c = rgb[id % P], xs = tr.x, ys = tr.y;
    let x = X0 + xs[0] * K, y = Y0 - ys[0] * K;
    for (let j = trails.every; ; j += trails.every) {
      const jj = Math.min(j, k - 1), nx = X0 + xs[jj] * K, ny = Y0 - ys[jj] * K;
      line(x, y, nx, ny, c, 0.55, 0);
      trailPoints++;
      x = nx; y = ny;
      if (jj === k - 1) break;
    }
  }
  const grey = [0x44, 0x44, 0x44];
  const scale = swarmScale(), ring = 6 * Math.max(scale, 0.4) * device.k;
  for (let i = 0; i < n; i++) {
    const x = X0 + f.x[i] * K, y = Y0 - f.y[i] * K, l = f.leader[i] === null ? undefined : at(f.leader[i]);
    if (l !== undefined) line(X0 + f.x[l] * K, Y0 - f.y[l] * K, x, y, grey, 0.7, 3);
  }
  // A slot's dashed circle: every other pair of its points, the same for every slot.
  const circle = [];
  const m = Math.max(8, Math.ceil(2 * Math.PI * ring));
  for (let j = 0; j < m; j++) {
    if (j % 4 < 2) circle.push(ring * Math.cos(2 * Math.PI * j / m), ring * Math.sin(2 * Math.PI * j / m));
  }
  for (let i = 0; i < n; i++) {
    const s = f.slot[i];
    if (!s) continue;
    const c = rgb[f.id[i] % P], sx = X0 + s[0] * K, sy = Y0 - s[1] * K;
    line(X0 + (f.x[i] + d * Math.cos(f.theta[i])) * K, Y0 - (f.y[i] + d * Math.sin(f.theta[i])) * K, sx, sy, c, 0.6, 0);
    for (let j = 0; j < circle.length; j += 2) put(Math.floor(sx + circle[j]), Math.floor(sy + circle[j + 1]), c[0], c[1], c[2], 1);
  }
  // Each body: the triangle (19, 0), (-12, 12), (-12, -12) filled in its colour (the pixels
  // whose centres are inside), outlined when it is 12 pixels long or more.
  const sk = scale * device.k, outline = 31 * sk >= 12, dark = [0x1d, 0x23, 0x30];
  for (let i = 0; i < n; i++) {
    const [r, g, b] = rgb[f.id[i] % P];
    const x = X0 + f.x[i] * K, y = Y0 - f.y[i] * K, c = Math.cos(f.theta[i]) * sk, sn = Math.sin(f.theta[i]) * sk;
    const ax = x + 19 * c, ay = y - 19 * sn;
    const bx = x - 12 * c + 12 * sn, by = y + 12 * sn + 12 * c;
    const qx = x - 12 * c - 12 * sn, qy = y + 12 * sn - 12 * c;
    const xa = Math.max(0, Math.floor(Math.min(ax, bx, qx))), xb = Math.min(cw - 1, Math.ceil(Math.max(ax, bx, qx)));
    const ya = Math.max(0, Math.floor(Math.min(ay, by, qy))), yb = Math.min(ch - 1, Math.ceil(Math.max(ay, by, qy)));
    const colour = 0xff000000 | (b << 16) | (g << 8) | r;
    for (let py = ya; py <= yb; py++) {
      const cy = py + 0.5;
      for (let px = xa; px <= xb; px++) {
        const cx = px + 0.5;
        const e1 = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
        const e2 = (qx - bx) * (cy - by) - (qy - by) * (cx - bx);
        const e3 = (ax - qx) * (cy - qy) - (ay - qy) * (cx - qx);
        if ((e1 >= 0 && e2 >= 0 && e3 >= 0) || (e1 <= 0 && e2 <= 0 && e3 <= 0)) buf[py * cw + px] = colour;
      }
    }
    if (outline) {
      line(ax, ay, bx, by, dark, 0.8, 0); line(bx, by, qx, qy, dark, 0.8, 0); line(qx, qy, ax, ay, dark, 0.8, 0);
    }
  }
  ctx.putImageData(img, 0, 0);
  return { scale, trailPoints };
}

// Each robot in the hidden #robot-list (at most LIST_MAX robots: a swarm's list is left empty,
// saying how many it leaves out).
function listRobots(f) {
  const list = $("robot-list"), n = f.id.length;
  list.dataset.omitted = n > LIST_MAX ? n : 0;
  if (n > LIST_MAX) { if (list.firstChild) list.replaceChildren(); return; }
  let html = "";
  for (let i = 0; i < n; i++) {
    const s = f.slot[i];
    html += `<li class="robot" data-id="${f.id[i]}" data-x="${f.x[i]}" data-y="${f.y[i]}" data-theta="${f.theta[i]}"` +
      ` data-leader="${f.leader[i] === null ? "" : f.leader[i]}" data-seen-ms="${state.seen.get(f.id[i])}"` +
      ` data-fill="${color(f.id[i])}"` +
      (s ? ` data-slot-x="${s[0]}" data-slot-y="${s[1]}"` : "") + "></li>";
  }
  list.innerHTML = html;
}

// Number of entries of `ts` (times, in order) at or before T.
function upper(ts, T) {
  let lo = 0, hi = ts.length;
  while (lo < hi) { const m = (lo + hi) >> 1; if (ts[m] <= T) lo = m + 1; else hi = m; }
  return lo;
}
// The same for points [t, ...].
function upperPts(pts, T) {
  let lo = 0, hi = pts.length;
  while (lo < hi) { const m = (lo + hi) >> 1; if (pts[m][0] <= T) lo = m + 1; else hi = m; }
  return lo;
}

// ---- the charts ----

// Round tick values (steps of 1, 2 or 5 times a power of ten) within [lo, hi]: of the steps,
// the one giving the count of ticks nearest `n` (the fewer on a tie).
function niceTicks(lo, hi, n) {
  const span = hi - lo;
  if (!(span > 0) || !isFinite(span)) return { step: 0, ticks: [lo] };
  const p = Math.pow(10, Math.floor(Math.log10(span)));
  let best = null;
  for (const m of [5, 2, 1, 0.5, 0.2, 0.1, 0.05, 0.02, 0.01]) {
    const step = m * p, ticks = [];
    for (let k = Math.ceil(lo / step - 1e-9); k * step <= hi + step * 1e-9; k++) ticks.push(k * step);
    if (!best || Math.abs(ticks.length - n) < Math.abs(best.ticks.length - n)) best = { step, ticks };
  }
  return best;
}
// A tick value with the decimals its step needs (in exponent form for steps below 0.001), zero
// without a sign.
function tickLabel(v, step) {
  if (Math.abs(v) < step * 1e-6) return step > 0 && step < 1e-3 ? "0" : (0).toFixed(decimals(step));
  const s = step > 0 && step < 1e-3
    ? v.toExponential(Math.max(0, Math.floor(Math.log10(Math.abs(v)) + 1e-9) - Math.floor(Math.log10(step) + 1e-9)))
    : v.toFixed(decimals(step));
  return s.replace(/^-/, "−");
}
const decimals = (step) => step > 0 ? Math.max(0, Math.min(12, -Math.floor(Math.log10(step) + 1e-9))) : 3;

// The steady state starts this long after each robot's first error sample (the paper's runs
// settle within 2 s; the plots' steady-state panels start there too). A swarm's spread starts
// it this long after its own first sample.
const SETTLE_S = 2;
const steadyOn = () => $("steady").checked;

// The lines of one chart: each follower's [id, [[t, v]]] (few followers), or the spread's
// {median, worst, p5, p95}, each [[t, v]] (a swarm).
function chartSeries(key, t0, upToT, steady) {
  const cut = (pts) => {
    const start = steady ? Math.max(t0, pts[0][0] + SETTLE_S) : t0;
    const from = upperPts(pts, start - 1e-9), to = upToT === undefined ? pts.length : upperPts(pts, upToT);
    return pts.slice(steady ? from : Math.max(0, from - 1), to);
  };
  if (state.aggregate) {
    if (state.spread.length === 0) return { spread: { median: [], worst: [], p5: [], p95: [] } };
    const vis = cut(state.spread);
    const of = (q) => vis.map(([t, s]) => [t, s[key][q]]);
    return { spread: { median: of("median"), worst: of("worst"), p5: of("p5"), p95: of("p95") } };
  }
  const lines = [];
  for (const [id, e] of state.errors) {
    if (e[key].length > 0) lines.push([id, cut(e[key])]);
  }
  return { lines };
}

function drawChart(svg, key, t0, t1, upToT) {
  svg.replaceChildren();
  const cw = 400, ch = 180, left = 46, right = 8, top = 8, bottom = 18;
  const steady = steadyOn();
  // In the steady state, the window starts SETTLE_S after the run's (replay) or the robot's
  // first sample, and the y range is that window's only.
  if (steady && state.meta.mode === "replay") t0 = Math.min(t0 + SETTLE_S, t1);
  const series = chartSeries(key, t0, upToT, steady);
  const all = series.spread ? Object.values(series.spread) : series.lines.map(([, vis]) => vis);
  let lo = Infinity, hi = -Infinity;
  for (const vis of all) for (const p of vis) if (isFinite(p[1])) { lo = Math.min(lo, p[1]); hi = Math.max(hi, p[1]); }
  if (!(lo <= hi)) { lo = -1e-3; hi = 1e-3; }
  // 10 % padding, zero in range when the full run's chart is shown, at least 1e-6 wide.
  if (!steady) { lo = Math.min(lo, 0); hi = Math.max(hi, 0); }
  const half = Math.max((hi - lo) / 2 * 1.1, 5e-7), mid = (lo + hi) / 2;
  lo = mid - half; hi = mid + half;
  svg.dataset.yLo = lo; svg.dataset.yHi = hi; svg.dataset.t0 = t0; svg.dataset.t1 = t1;
  svg.dataset.steady = steady ? "1" : "0";
  svg.dataset.series = series.spread ? "spread" : "robots";
  const span = Math.max(t1 - t0, 1e-6);
  const X = (t) => left + (t - t0) / span * (cw - left - right);
  const Y = (v) => top + (hi - v) / (hi - lo) * (ch - top - bottom);
  const ys = niceTicks(lo, hi, 5);
  for (const v of ys.ticks) {
    el("line", { class: "grid", x1: left, x2: cw - right, y1: Y(v), y2: Y(v) }, svg);
    el("text", { class: "tick y", x: left - 4, y: Y(v) + 3.5, "text-anchor": "end" }, svg).textContent = tickLabel(v, ys.step);
  }
  const xs = niceTicks(t0, t1, 5);
  for (const t of xs.ticks) {
    el("line", { class: "grid", x1: X(t), x2: X(t), y1: top, y2: ch - bottom }, svg);
    el("text", { class: "tick x", x: X(t), y: ch - 5, "text-anchor": "middle" }, svg).textContent = tickLabel(t, xs.step);
  }
  if (lo < 0 && hi > 0) el("line", { class: "axis", x1: left, x2: cw - right, y1: Y(0), y2: Y(0) }, svg);
  el("rect", { class: "frame", x: left, y: top, width: cw - left - right, height: ch - top - bottom }, svg);
  const points = (vis) => {
    let s = "";
    for (const p of vis) s += X(p[0]).toFixed(1) + "," + Y(p[1]).toFixed(1) + " ";
    return s;
  };
  if (series.spread) {
    const { median, worst, p5, p95 } = series.spread;
    el("polygon", { class: "band", points: points(p5) + points(p95.slice().reverse()) }, svg);
    el("polyline", { class: "median", points: points(median) }, svg);
    el("polyline", { class: "worst", points: points(worst) }, svg);
  } else {
    for (const [id, vis] of series.lines) el("polyline", { points: points(vis), stroke: color(id), "data-id": id }, svg);
  }
  // The time axis's unit under the y labels, clear of the last time tick.
  el("text", { class: "unit", x: left - 12, y: ch - 5, "text-anchor": "end" }, svg).textContent = "t (s)";
  if (all.every((vis) => vis.length === 0) && steady)
    el("text", { class: "note", x: (left + cw) / 2, y: ch / 2, "text-anchor": "middle" }, svg).textContent =
      state.aggregate ? `the steady state starts ${SETTLE_S} s after the first sample`
        : `the steady state starts ${SETTLE_S} s after each robot's first sample`;
}

function drawLegend(f) {
  const n = f.id.length;
  const ref = f.reference ? '<span><i class="ref"></i>reference (dashed path, hollow marker)</span>' : "";
  let html = "";
  if (n > FEW) {
    const leaders = f.leader.filter((l) => l === null).length;
    html += `<span class="robots">${n} robots (${leaders} without a leader, ${n - leaders} following), ` +
      `each in its id's colour (id mod ${state.meta.palette.length})</span>`;
  }
  if (state.aggregate) {
    const s = f.spread;
    html += `<span class="series"><i class="median"></i>median of the followers</span>` +
      `<span class="series"><i class="worst"></i>worst follower (largest |error|) at each tick</span>` +
      `<span class="series"><i class="band"></i>5–95 % of the followers</span>`;
    if (s) html += `<span class="worst-now">at t = ${f.t.toFixed(3)} s, of ${s.followers} followers: worst separation ` +
      `robot ${s.sep.worst_id} (${fmt(s.sep.worst, 4)} m), worst bearing robot ${s.bearing.worst_id} (${fmt(s.bearing.worst, 4)} rad)</span>`;
  } else if (n <= LIST_MAX) {
    for (let i = 0; i < n; i++) {
      html += `<span><i style="background:${color(f.id[i])}"></i>robot ${f.id[i]}` +
        (f.leader[i] === null ? " (leader)" : ` (follower of ${f.leader[i]})`) + "</span>";
    }
  }
  $("legend").innerHTML = html + ref;
}

// ---- the status line ----

function drawStatus(frame, tps, rtf, what) {
  const s = $("status"), n = frame.id.length;
  s.dataset.tick = frame.tick;
  s.dataset.robots = n;
  s.dataset.frames = state.received;
  if (state.firstTick === null) state.firstTick = frame.tick;
  s.dataset.firstTick = state.firstTick;
  s.textContent = `tick ${frame.tick} · t = ${frame.t.toFixed(3)} s · ${n} robots · ` +
    `${fmt(tps, 0)} ticks/s · ${fmt(rtf, 2)}× real time · ${what}`;
}

function chartWindow(frameT) {
  const t1 = state.meta.mode === "replay" ? state.frames[state.frames.length - 1].t : Math.max(frameT, LIVE_WINDOW);
  const t0 = state.meta.mode === "replay" ? state.frames[0].t : t1 - LIVE_WINDOW;
  return [t0, t1];
}

function drawCharts(upToT) {
  const [t0, t1] = chartWindow(state.shown.t);
  drawChart($("chart-sep"), "sep", t0, t1, upToT);
  drawChart($("chart-bearing"), "bearing", t0, t1, upToT);
}

function render(frame, upToT, tps, rtf, what) {
  const start = performance.now();
  state.shown = frame;
  drawWorld(frame, upToT);
  const mid = performance.now();
  drawCharts(upToT);
  document.body.dataset.chartsMs = (performance.now() - mid).toFixed(2);
  document.body.dataset.worldMs = (mid - start).toFixed(2);
  drawLegend(frame);
  drawStatus(frame, tps, rtf, what);
  const ms = performance.now() - start, d = state.draws, b = document.body.dataset;
  d.n++; d.sum += ms; d.max = Math.max(d.max, ms); d.min = Math.min(d.min, ms);
  b.drawMs = ms.toFixed(2); b.drawMsMean = (d.sum / d.n).toFixed(2); b.drawMsMax = d.max.toFixed(2);
  b.drawMsMin = d.min.toFixed(2);
  b.draws = d.n;
  if (d.n === 1) {
    b.openMs = performance.now().toFixed(0);
    for (let i = 0; i < REDRAW; i++) render(frame, upToT, tps, rtf, what);
  }
}

function record(f, cap) {
  const n = f.id.length;
  const keep = cap ? Math.max(20, Math.min(cap, Math.floor(LIVE_POINTS / Math.max(1, n)))) : 0;
  for (let i = 0; i < n; i++) {
    const id = f.id[i];
    let tr = state.trails.get(id);
    if (!tr) { tr = { t: [], x: [], y: [] }; state.trails.set(id, tr); }
    tr.t.push(f.t); tr.x.push(f.x[i]); tr.y.push(f.y[i]);
    if (keep && tr.t.length > keep) { const c = tr.t.length - keep; tr.t.splice(0, c); tr.x.splice(0, c); tr.y.splice(0, c); }
  }
  if (f.errors) {
    for (let j = 0; j < f.errors.id.length; j++) {
      const id = f.errors.id[j];
      if (!state.errors.has(id)) state.errors.set(id, { sep: [], bearing: [] });
      const e = state.errors.get(id);
      e.sep.push([f.t, f.errors.sep[j]]);
      e.bearing.push([f.t, f.errors.bearing[j]]);
      if (cap && e.sep.length > cap) { e.sep.splice(0, e.sep.length - cap); e.bearing.splice(0, e.bearing.length - cap); }
    }
  }
  if (f.spread) {
    state.spread.push([f.t, f.spread]);
    if (cap && state.spread.length > cap) state.spread.splice(0, state.spread.length - cap);
    // More followers than get a line each: the charts show the spread from now on.
    if (!f.errors) state.aggregate = true;
  }
}

// ---- replay ----

// With `hold`, synchronously (the script, and so the load event, waits for the data; every
// later step is a microtask, run before the parser goes on).
const SYNC = params.has("hold");

async function getJson(url) {
  if (SYNC) {
    const x = new XMLHttpRequest();
    x.open("GET", url, false);
    x.send();
    if (x.status !== 200) throw new Error(url + ": " + x.status + " " + x.responseText);
    return JSON.parse(x.responseText);
  }
  const r = await fetch(url, { cache: "no-store" });
  if (!r.ok) throw new Error(url + ": " + r.status + " " + (await r.text()));
  return r.json();
}

function replayFrame() {
  const f = state.frames[state.index];
  const what = state.playing ? "playing" : "paused";
  // Paused too: the speed it plays at (the speed setting), not zeros.
  render(f, state.simT, state.speed / state.meta.step, state.speed, what);
  $("seek").value = state.index;
}

async function startReplay() {
  document.body.classList.add("replay");
  $("mode").textContent = "replay of " + state.meta.name;
  state.frames = await getJson("/api/frames");
  for (const f of state.frames) record(f, 0);
  const e = extent();
  for (const tr of state.trails.values()) for (let j = 0; j < tr.t.length; j++) e.add(tr.x[j], tr.y[j]);
  for (const p of state.meta.reference) e.add(p[0], p[1]);
  state.bounds = fitBounds(e);
  const seek = $("seek");
  seek.max = state.frames.length - 1;
  state.index = 0;
  state.simT = state.frames[0].t;
  state.playing = params.get("paused") !== "1";
  if (params.has("speed") && Number(params.get("speed")) > 0) {
    state.speed = Number(params.get("speed"));
    $("speed").value = params.get("speed");
  }
  const want = params.get("tick");
  if (want !== null) {
    const tick = want === "last" ? state.meta.last_tick : Number(want);
    const exact = await getJson("/api/frame?tick=" + tick);
    state.index = Math.max(0, upper(state.frames.map((f) => f.t), exact.t) - 1);
    state.simT = exact.t;
    state.received = 1;
    render(exact, exact.t, state.speed / state.meta.step, state.speed, state.playing ? "playing" : "paused");
    seek.value = state.index;
  } else {
    replayFrame();
  }
  $("play").textContent = state.playing ? "pause" : "play";
  $("play").onclick = () => {
    if (!state.playing && state.index >= state.frames.length - 1) {
      state.index = 0; state.simT = state.frames[0].t;
    }
    state.playing = !state.playing;
    $("play").textContent = state.playing ? "pause" : "play";
    replayFrame();
  };
  seek.oninput = () => {
    state.index = Number(seek.value);
    state.simT = state.frames[state.index].t;
    replayFrame();
  };
  // A change of speed shows at once, paused too.
  $("speed").onchange = () => { state.speed = Number($("speed").value); if (!state.playing) replayFrame(); };
  window.onresize = () => { if (state.shown) render(state.shown, state.simT, state.speed / state.meta.step, state.speed, state.playing ? "playing" : "paused"); };
  let last = performance.now();
  const step = (now) => {
    const dt = Math.min(0.25, (now - last) / 1000);
    last = now;
    if (state.playing) {
      const was = state.index;
      state.simT += dt * state.speed;
      while (state.index < state.frames.length - 1 && state.frames[state.index + 1].t <= state.simT) state.index++;
      if (state.index >= state.frames.length - 1) {
        state.playing = false;
        $("play").textContent = "play";
      }
      // Drawn again when another frame is due (or the replay stops): the world and charts are
      // those of a frame, whatever the time between frames.
      if (state.index !== was || !state.playing) {
        state.received++;
        replayFrame();
      }
    }
    requestAnimationFrame(step);
  };
  requestAnimationFrame(step);
}

// ---- live ----

async function startLive() {
  document.body.classList.add("live");
  $("mode").textContent = "live: simulation " + state.meta.sim;
  state.bounds = fitBounds(extent());
  let pending = null;
  // The newest frame at once, then the stream.
  const first = await getJson("/api/frame");
  if (first !== null) {
    state.received++;
    record(first, LIVE_TRAIL);
    const e = extent();
    for (let i = 0; i < first.id.length; i++) e.add(first.x[i], first.y[i]);
    state.bounds = fitBounds(e);
    render(first, undefined, first.tps, first.realtime, first.ended ? "run ended" : "live");
  }
  const source = new EventSource("/api/stream");
  source.onmessage = (ev) => {
    const f = JSON.parse(ev.data);
    if (f === null) return;
    if (state.shown && f.tick < state.shown.tick) {
      // A new run of the same simulation name: start afresh.
      state.trails.clear(); state.errors.clear(); state.seen.clear();
      state.spread = []; state.aggregate = false;
      state.refTrail = []; state.firstTick = null;
    }
    state.received++;
    record(f, LIVE_TRAIL);
    if (f.reference) {
      state.refTrail.push([f.reference[0], f.reference[1]]);
      if (state.refTrail.length > LIVE_TRAIL) state.refTrail.splice(0, state.refTrail.length - LIVE_TRAIL);
    }
    pending = f;
  };
  source.onerror = () => {
    if (state.shown) drawStatus(state.shown, null, null, "disconnected (retrying)");
    else $("status").textContent = "disconnected (retrying)";
  };
  // Draw at most once per animation frame, the newest frame only.
  const drawOnce = () => {
    if (pending) {
      const f = pending;
      pending = null;
      const e = extent();
      for (const id of f.id) {
        const tr = state.trails.get(id);
        if (tr) for (let j = 0; j < tr.t.length; j++) e.add(tr.x[j], tr.y[j]);
      }
      for (const p of state.refTrail) e.add(p[0], p[1]);
      const b = fitBounds(e);
      if (!state.bounds || Math.abs(b.k - state.bounds.k) / b.k > 0.02 ||
          Math.abs(b.cx - state.bounds.cx) * b.k > 2 || Math.abs(b.cy - state.bounds.cy) * b.k > 2) {
        state.bounds = b;
      }
      render(f, undefined, f.tps, f.realtime, f.ended ? "run ended" : "live");
    }
  };
  window.onresize = () => { if (state.shown) render(state.shown, undefined, state.shown.tps, state.shown.realtime, state.shown.ended ? "run ended" : "live"); };
  const draw = () => { drawOnce(); requestAnimationFrame(draw); };
  requestAnimationFrame(draw);
  // A headless or hidden page may run no animation frames: draw on a timer too.
  setInterval(drawOnce, 100);
}

(async () => {
  try {
    state.meta = await getJson("/api/meta");
    $("steady").checked = params.get("steady") === "1";
    $("steady").onchange = () => {
      if (!state.shown) return;
      drawCharts(state.meta.mode === "replay" ? state.simT : undefined);
    };
    $("title").textContent = state.meta.name;
    document.title = state.meta.name + " · formation view";
    if (state.meta.mode === "replay") await startReplay(); else await startLive();
    document.body.dataset.ready = "1";
  } catch (e) {
    $("status").textContent = "error: " + e.message;
    document.body.dataset.error = e.message;
  }
})();
