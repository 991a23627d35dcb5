// The formation view: draws what the server sends (see orchestrator/src/view/scene.rs) as SVG.
// Replay: /api/meta, /api/frames (every `stride` ticks), /api/frame?tick=N (one tick exactly),
// played, paused, sought and sped up here. Live: /api/stream (server-sent events, newest frame).
// URL parameters: tick=N|last (show that tick), paused=1, speed=X (replay), hold=MS (for a headless browser's
// --dump-dom or --screenshot: the page loads its data synchronously, so that its load event
// comes after its first drawing, and holds the load event back MS ms more).
"use strict";

const NS = "http://www.w3.org/2000/svg";
const W = 800, H = 600, PAD = 36;
const LIVE_TRAIL = 3000;     // points kept per robot in live mode
const LIVE_WINDOW = 30;      // s of errors shown in live mode

const params = new URLSearchParams(location.search);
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
  trails: new Map(),   // robot id -> [[t, x, y], ...]
  refTrail: [],        // live: the reference path so far
  errors: new Map(),   // robot id -> {sep: [[t, v]], bearing: [[t, v]]}
  seen: new Map(),     // robot id -> Date.now() when first on screen
  firstTick: null,
  received: 0,
};

// ---- the world view ----

function fitBounds(points) {
  let minx = Infinity, maxx = -Infinity, miny = Infinity, maxy = -Infinity;
  for (const [x, y] of points) {
    if (!isFinite(x) || !isFinite(y)) continue;
    minx = Math.min(minx, x); maxx = Math.max(maxx, x);
    miny = Math.min(miny, y); maxy = Math.max(maxy, y);
  }
  if (!isFinite(minx)) { minx = -5; maxx = 5; miny = -5; maxy = 5; }
  const span = Math.max(maxx - minx, maxy - miny, 4);
  const cx = (minx + maxx) / 2, cy = (miny + maxy) / 2;
  const k = Math.min((W - 2 * PAD) / Math.max(maxx - minx, span * 0.25),
                     (H - 2 * PAD) / Math.max(maxy - miny, span * 0.25));
  return { cx, cy, k };
}
const px = (x) => W / 2 + (x - state.bounds.cx) * state.bounds.k;
const py = (y) => H / 2 - (y - state.bounds.cy) * state.bounds.k;

function drawGrid() {
  const g = $("grid");
  g.replaceChildren();
  const b = state.bounds;
  const target = 80 / b.k; // about 80 px between lines
  const p = Math.pow(10, Math.floor(Math.log10(target)));
  const step = [1, 2, 5, 10].map((m) => m * p).find((s) => s >= target) || p * 10;
  const x0 = b.cx - W / 2 / b.k, x1 = b.cx + W / 2 / b.k;
  const y0 = b.cy - H / 2 / b.k, y1 = b.cy + H / 2 / b.k;
  for (let x = Math.ceil(x0 / step) * step; x <= x1; x += step)
    el("line", { x1: px(x), x2: px(x), y1: 0, y2: H }, g);
  for (let y = Math.ceil(y0 / step) * step; y <= y1; y += step)
    el("line", { x1: 0, x2: W, y1: py(y), y2: py(y) }, g);
  $("scale").textContent = "grid " + +step.toPrecision(3) + " m";
}

function polyPoints(pts) {
  let s = "";
  for (const p of pts) s += px(p[p.length - 2]).toFixed(1) + "," + py(p[p.length - 1]).toFixed(1) + " ";
  return s;
}

function drawWorld(frame, upToT) {
  // Trails, to the shown time.
  const trails = $("trails");
  trails.replaceChildren();
  for (const [id, pts] of state.trails) {
    let n = pts.length;
    if (upToT !== undefined) { n = upper(pts, upToT); }
    if (n < 2) continue;
    if (!frame.robots.some((r) => r.id === id) && upToT === undefined) continue;
    el("polyline", { points: polyPoints(pts.slice(0, n)), stroke: color(id), "data-id": id }, trails);
  }
  const refPts = state.meta.mode === "replay" ? state.meta.reference : state.refTrail;
  $("ref-path").setAttribute("points", polyPoints(refPts));

  const byId = new Map(frame.robots.map((r) => [r.id, r]));
  const links = $("links"), slots = $("slots"), robots = $("robots"), ref = $("reference");
  links.replaceChildren(); slots.replaceChildren(); robots.replaceChildren(); ref.replaceChildren();
  const d = state.meta.front_offset;
  for (const r of frame.robots) {
    const l = r.leader !== null ? byId.get(r.leader) : undefined;
    if (l) el("line", { x1: px(l.x), y1: py(l.y), x2: px(r.x), y2: py(r.y), "data-from": l.id, "data-to": r.id }, links);
    if (r.slot) {
      const fx = r.x + d * Math.cos(r.theta), fy = r.y + d * Math.sin(r.theta);
      el("line", { x1: px(fx), y1: py(fy), x2: px(r.slot[0]), y2: py(r.slot[1]), stroke: color(r.id) }, slots);
      el("circle", { class: "slot", cx: px(r.slot[0]), cy: py(r.slot[1]), r: 6, stroke: color(r.id),
        "data-id": r.id, "data-x": r.slot[0], "data-y": r.slot[1] }, slots);
    }
  }
  if (frame.reference) {
    const [x, y, th] = frame.reference;
    const g = el("g", { id: "ref-robot", transform: `translate(${px(x)},${py(y)})`, "data-x": x, "data-y": y, "data-theta": th }, ref);
    // Hollow, a little larger than a robot (the leader sits on it); named in the legend, not
    // beside it, where a label would cover the robots around it.
    el("polygon", { points: "22,0 -13,13 -13,-13", transform: `rotate(${-th * 180 / Math.PI})` }, g);
  }
  for (const r of frame.robots) {
    if (!state.seen.has(r.id)) state.seen.set(r.id, Date.now());
    const g = el("g", {
      class: "robot", transform: `translate(${px(r.x).toFixed(2)},${py(r.y).toFixed(2)})`,
      "data-id": r.id, "data-x": r.x, "data-y": r.y, "data-theta": r.theta,
      "data-leader": r.leader === null ? "" : r.leader, "data-seen-ms": state.seen.get(r.id),
    }, robots);
    el("polygon", { points: "19,0 -12,12 -7,0 -12,-12", fill: color(r.id),
      transform: `rotate(${(-r.theta * 180 / Math.PI).toFixed(2)})` }, g);
    el("text", { x: 13, y: -13 }, g).textContent = String(r.id);
  }
}

// Number of points of `pts` ([t, ...] in time order) with t <= T.
function upper(pts, T) {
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
// settle within 2 s; the plots' steady-state panels start there too).
const SETTLE_S = 2;
const steadyOn = () => $("steady").checked;

function drawChart(svg, key, t0, t1, upToT) {
  svg.replaceChildren();
  const cw = 400, ch = 180, left = 46, right = 8, top = 8, bottom = 18;
  const steady = steadyOn();
  // In the steady state, the window starts SETTLE_S after the run's (replay) or the robot's
  // first sample, and the y range is that window's only.
  if (steady && state.meta.mode === "replay") t0 = Math.min(t0 + SETTLE_S, t1);
  let lo = Infinity, hi = -Infinity;
  const series = [];
  for (const [id, e] of state.errors) {
    const pts = e[key];
    if (pts.length === 0) continue;
    const start = steady ? Math.max(t0, pts[0][0] + SETTLE_S) : t0;
    const from = upper(pts, start - 1e-9), to = upToT === undefined ? pts.length : upper(pts, upToT);
    const vis = pts.slice(steady ? from : Math.max(0, from - 1), to);
    for (const p of vis) if (isFinite(p[1])) { lo = Math.min(lo, p[1]); hi = Math.max(hi, p[1]); }
    series.push([id, vis]);
  }
  if (!(lo <= hi)) { lo = -1e-3; hi = 1e-3; }
  // 10 % padding, zero in range when the full run's chart is shown, at least 1e-6 wide.
  if (!steady) { lo = Math.min(lo, 0); hi = Math.max(hi, 0); }
  const half = Math.max((hi - lo) / 2 * 1.1, 5e-7), mid = (lo + hi) / 2;
  lo = mid - half; hi = mid + half;
  svg.dataset.yLo = lo; svg.dataset.yHi = hi; svg.dataset.t0 = t0; svg.dataset.t1 = t1;
  svg.dataset.steady = steady ? "1" : "0";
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
  for (const [id, vis] of series) {
    let s = "";
    for (const p of vis) s += X(p[0]).toFixed(1) + "," + Y(p[1]).toFixed(1) + " ";
    el("polyline", { points: s, stroke: color(id), "data-id": id }, svg);
  }
  // The time axis's unit under the y labels, clear of the last time tick.
  el("text", { class: "unit", x: left - 12, y: ch - 5, "text-anchor": "end" }, svg).textContent = "t (s)";
  if (series.every(([, vis]) => vis.length === 0) && steady)
    el("text", { class: "note", x: (left + cw) / 2, y: ch / 2, "text-anchor": "middle" }, svg).textContent =
      `the steady state starts ${SETTLE_S} s after each robot's first sample`;
}

function drawLegend(frame) {
  const ids = frame.robots.map((r) => r);
  $("legend").innerHTML = ids.map((r) =>
    `<span><i style="background:${color(r.id)}"></i>robot ${r.id}` +
    (r.leader === null ? " (leader)" : ` (follower of ${r.leader})`) + "</span>").join("") +
    (frame.reference ? '<span><i class="ref"></i>reference (dashed path, hollow marker)</span>' : "");
}

// ---- the status line ----

function drawStatus(frame, tps, rtf, what) {
  const s = $("status");
  s.dataset.tick = frame.tick;
  s.dataset.robots = frame.robots.length;
  s.dataset.frames = state.received;
  if (state.firstTick === null) state.firstTick = frame.tick;
  s.dataset.firstTick = state.firstTick;
  s.textContent = `tick ${frame.tick} · t = ${frame.t.toFixed(3)} s · ${frame.robots.length} robots · ` +
    `${fmt(tps, 0)} ticks/s · ${fmt(rtf, 2)}× real time · ${what}`;
}

function render(frame, upToT, tps, rtf, what) {
  state.shown = frame;
  drawWorld(frame, upToT);
  const t1 = state.meta.mode === "replay" ? state.frames[state.frames.length - 1].t : Math.max(frame.t, LIVE_WINDOW);
  const t0 = state.meta.mode === "replay" ? state.frames[0].t : t1 - LIVE_WINDOW;
  drawChart($("chart-sep"), "sep", t0, t1, upToT);
  drawChart($("chart-bearing"), "bearing", t0, t1, upToT);
  drawLegend(frame);
  drawStatus(frame, tps, rtf, what);
}

function record(frame, cap) {
  for (const r of frame.robots) {
    if (!state.trails.has(r.id)) state.trails.set(r.id, []);
    const tr = state.trails.get(r.id);
    tr.push([frame.t, r.x, r.y]);
    if (cap && tr.length > cap) tr.splice(0, tr.length - cap);
    if (r.sep_err !== null && r.bearing_err !== null) {
      if (!state.errors.has(r.id)) state.errors.set(r.id, { sep: [], bearing: [] });
      const e = state.errors.get(r.id);
      e.sep.push([frame.t, r.sep_err]);
      e.bearing.push([frame.t, r.bearing_err]);
      if (cap && e.sep.length > cap) { e.sep.splice(0, e.sep.length - cap); e.bearing.splice(0, e.bearing.length - cap); }
    }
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
  const all = [];
  for (const pts of state.trails.values()) for (const p of pts) all.push([p[1], p[2]]);
  for (const p of state.meta.reference) all.push(p);
  state.bounds = fitBounds(all);
  drawGrid();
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
    state.index = Math.max(0, upper(state.frames.map((f) => [f.t]), exact.t) - 1);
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
  let last = performance.now();
  const step = (now) => {
    const dt = Math.min(0.25, (now - last) / 1000);
    last = now;
    if (state.playing) {
      state.simT += dt * state.speed;
      while (state.index < state.frames.length - 1 && state.frames[state.index + 1].t <= state.simT) state.index++;
      if (state.index >= state.frames.length - 1) {
        state.playing = false;
        $("play").textContent = "play";
      }
      state.received++;
      replayFrame();
    }
    requestAnimationFrame(step);
  };
  requestAnimationFrame(step);
}

// ---- live ----

async function startLive() {
  document.body.classList.add("live");
  $("mode").textContent = "live: simulation " + state.meta.sim;
  state.bounds = fitBounds([]);
  drawGrid();
  let pending = null;
  // The newest frame at once, then the stream.
  const first = await getJson("/api/frame");
  if (first !== null) {
    state.received++;
    record(first, LIVE_TRAIL);
    const pts = first.robots.map((r) => [r.x, r.y]);
    state.bounds = fitBounds(pts);
    drawGrid();
    render(first, undefined, first.tps, first.realtime, first.ended ? "run ended" : "live");
  }
  const source = new EventSource("/api/stream");
  source.onmessage = (ev) => {
    const f = JSON.parse(ev.data);
    if (f === null) return;
    if (state.shown && f.tick < state.shown.tick) {
      // A new run of the same simulation name: start afresh.
      state.trails.clear(); state.errors.clear(); state.seen.clear();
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
      const pts = [];
      for (const r of f.robots) for (const p of state.trails.get(r.id) || []) pts.push([p[1], p[2]]);
      for (const p of state.refTrail) pts.push(p);
      const b = fitBounds(pts);
      if (!state.bounds || Math.abs(b.k - state.bounds.k) / b.k > 0.02 ||
          Math.abs(b.cx - state.bounds.cx) * b.k > 2 || Math.abs(b.cy - state.bounds.cy) * b.k > 2) {
        state.bounds = b;
        drawGrid();
      }
      render(f, undefined, f.tps, f.realtime, f.ended ? "run ended" : "live");
    }
  };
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
      const upTo = state.meta.mode === "replay" ? state.simT : undefined;
      const t1 = state.meta.mode === "replay" ? state.frames[state.frames.length - 1].t : Math.max(state.shown.t, LIVE_WINDOW);
      const t0 = state.meta.mode === "replay" ? state.frames[0].t : t1 - LIVE_WINDOW;
      drawChart($("chart-sep"), "sep", t0, t1, upTo);
      drawChart($("chart-bearing"), "bearing", t0, t1, upTo);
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
