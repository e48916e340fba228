// The quad inspector page: draws the server's PNGs on canvases (nearest-neighbour
// zoom, quad grid and tile borders from 4x), keeps its state in the URL hash so a view
// can be shared, and shows /api/pixel's report (the records `quadraster inspect`
// prints) for a clicked pixel. No framework and nothing fetched from elsewhere.
"use strict";

const $ = (id) => document.getElementById(id);
let info = null;
const st = {};            // the state the hash keeps
const panes = [
  { canvas: $("canvas-a"), label: $("label-a"), bitmap: null, aa: null },
  { canvas: $("canvas-b"), label: $("label-b"), bitmap: null, aa: null },
];
let generation = 0;       // drops answers of superseded renders
let report = null;

// ---- state <-> hash ----
function defaults() {
  return {
    view: "color", quantity: info.quantity, aa: "scene", glint: "scene", exposure: 1,
    side: false, eye: info.camera.eye, target: info.camera.target, fov: info.camera.fov,
    zoom: 0, cx: info.width / 2, cy: info.height / 2, px: null, py: null,
  };
}
function readHash() {
  Object.assign(st, defaults());
  const h = new URLSearchParams(location.hash.slice(1));
  const num = (k) => (h.has(k) && isFinite(+h.get(k)) ? +h.get(k) : null);
  const vec = (k) => {
    const v = (h.get(k) || "").split(",").map(Number);
    return v.length === 3 && v.every(isFinite) ? v : null;
  };
  for (const k of ["view", "quantity", "aa", "glint"]) if (h.has(k)) st[k] = h.get(k);
  for (const k of ["exposure", "fov", "zoom", "cx", "cy", "px", "py"]) if (num(k) !== null) st[k] = num(k);
  for (const k of ["eye", "target"]) if (vec(k)) st[k] = vec(k);
  st.side = h.get("side") === "1";
}
function writeHash() {
  const h = new URLSearchParams();
  for (const k of ["view", "quantity", "aa", "glint", "exposure", "fov"]) h.set(k, st[k]);
  h.set("eye", st.eye.map(round).join(","));
  h.set("target", st.target.map(round).join(","));
  if (st.side) h.set("side", "1");
  h.set("zoom", round(st.zoom)); h.set("cx", round(st.cx)); h.set("cy", round(st.cy));
  if (st.px !== null) { h.set("px", st.px); h.set("py", st.py); }
  history.replaceState(null, "", "#" + h.toString());
}
const round = (v) => Math.round(v * 1e5) / 1e5;

// The query of a frame, with the specular AA method of a pane.
function frameQuery(aa) {
  const q = new URLSearchParams();
  q.set("view", st.view); q.set("quantity", st.quantity); q.set("aa", aa);
  q.set("glint", st.glint); q.set("exposure", st.exposure);
  q.set("eye", st.eye.join(",")); q.set("target", st.target.join(",")); q.set("fov", st.fov);
  return q;
}

// ---- controls ----
function fillSelect(id, names, value) {
  const s = $(id);
  s.innerHTML = "";
  for (const n of names) {
    const o = document.createElement("option");
    o.value = n; o.textContent = n; s.appendChild(o);
  }
  s.value = value;
}
function syncControls() {
  fillSelect("view", info.views, st.view);
  fillSelect("quantity", info.quantities, st.quantity);
  fillSelect("aa", ["scene"].concat(info.specular_aa), st.aa);
  fillSelect("glint", ["scene"].concat(info.glint_methods), st.glint);
  $("exposure").value = st.exposure;
  $("fov").value = st.fov;
  $("side").checked = st.side;
}
for (const id of ["view", "quantity", "aa", "glint"]) {
  // The report does not depend on the view, so only the others inspect again.
  $(id).addEventListener("change", () => { st[id] = $(id).value; changed(id !== "view"); });
}
$("exposure").addEventListener("change", () => { st.exposure = +$("exposure").value || 1; changed(false); });
$("fov").addEventListener("change", () => { st.fov = +$("fov").value || st.fov; changed(true); });
$("side").addEventListener("change", () => { st.side = $("side").checked; changed(true); });
$("zoom-in").addEventListener("click", () => zoomBy(2));
$("zoom-out").addEventListener("click", () => zoomBy(0.5));
$("fit").addEventListener("click", () => { st.zoom = 0; st.cx = info.width / 2; st.cy = info.height / 2; writeHash(); draw(); });
for (const b of document.querySelectorAll("[data-cam]")) {
  b.addEventListener("click", () => camera(b.dataset.cam));
}

// ---- camera (orbit about the target, pan, dolly, fov) ----
const sub = (a, b) => a.map((v, i) => v - b[i]);
const add = (a, b) => a.map((v, i) => v + b[i]);
const mul = (a, k) => a.map((v) => v * k);
const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
const norm = (a) => mul(a, 1 / Math.hypot(...a));
function rotate(v, axis, angle) { // Rodrigues
  const k = norm(axis), c = Math.cos(angle), s = Math.sin(angle);
  return add(add(mul(v, c), mul(cross(k, v), s)), mul(k, dot(k, v) * (1 - c)));
}
function orbit(yaw, pitch) {
  const up = info.camera.up;
  let d = sub(st.eye, st.target);
  d = rotate(d, up, yaw);
  const right = cross(d, up);
  const next = rotate(d, right, pitch);
  // Stop short of the poles, where the view direction would meet the up vector.
  if (Math.abs(dot(norm(next), norm(up))) < 0.995) d = next;
  st.eye = add(st.target, d);
}
function camera(op) {
  const step = Math.PI / 18;
  const d = sub(st.eye, st.target);
  const dist = Math.hypot(...d);
  const fwd = norm(mul(d, -1));
  const right = norm(cross(fwd, info.camera.up));
  const up = cross(right, fwd);
  const pan = (v) => { const m = mul(v, dist * 0.05); st.eye = add(st.eye, m); st.target = add(st.target, m); };
  switch (op) {
    case "orbit-left": orbit(-step, 0); break;
    case "orbit-right": orbit(step, 0); break;
    case "orbit-up": orbit(0, step); break;
    case "orbit-down": orbit(0, -step); break;
    case "pan-left": pan(mul(right, -1)); break;
    case "pan-right": pan(right); break;
    case "pan-up": pan(up); break;
    case "pan-down": pan(mul(up, -1)); break;
    case "dolly-in": st.eye = add(st.target, mul(d, 0.8)); break;
    case "dolly-out": st.eye = add(st.target, mul(d, 1.25)); break;
    case "reset": st.eye = info.camera.eye; st.target = info.camera.target; st.fov = info.camera.fov; break;
  }
  $("fov").value = st.fov;
  changed(true);
}

// ---- rendering ----
function setStatus(state, text) {
  document.body.dataset.state = state;
  $("status").textContent = text;
}
function changed(reinspect) {
  writeHash();
  load(reinspect);
}
async function pollProgress(gen) {
  while (gen === generation && document.body.dataset.state === "rendering") {
    try {
      const p = await (await fetch("/api/progress")).json();
      if (gen === generation && p.busy && p.total > 0) {
        setStatus("rendering", `rendering… ${Math.round((100 * p.done) / p.total)}%`);
      }
    } catch (e) { /* the next poll tells */ }
    await new Promise((r) => setTimeout(r, 200));
  }
}
// One image request at a time: a change made while one renders is drawn after it
// (the latest state only), so quick clicks do not queue renders on the server.
let loading = false, pendingLoad = null;
async function load(reinspect) {
  if (loading) { pendingLoad = Boolean(pendingLoad) || reinspect; return; }
  loading = true;
  try { await loadNow(reinspect); } finally { loading = false; }
  if (pendingLoad !== null) { const r = pendingLoad; pendingLoad = null; load(r); }
}
async function loadNow(reinspect) {
  const gen = ++generation;
  const shown = st.side ? [0, 1] : [0];
  $("pane-b").classList.toggle("hidden", !st.side);
  panes[0].aa = st.side ? "none" : st.aa;
  panes[1].aa = st.aa;
  panes[0].label.textContent = st.side ? "unfiltered (none)" : `specular AA: ${st.aa}`;
  panes[1].label.textContent = `filter: ${st.aa}`;
  setStatus("rendering", "rendering…");
  pollProgress(gen);
  let ms = [];
  for (const i of shown) {
    const pane = panes[i];
    let r;
    try {
      r = await fetch("/api/image?" + frameQuery(pane.aa));
    } catch (e) {
      if (gen === generation) setStatus("error", `the server did not answer: ${e}`);
      return;
    }
    if (gen !== generation) return;
    if (!r.ok) { setStatus("error", await r.text()); return; }
    const legend = r.headers.get("X-Legend");
    ms.push(r.headers.get("X-Render-Ms"));
    const bitmap = await createImageBitmap(await r.blob());
    if (gen !== generation) return;
    pane.bitmap = bitmap;
    $("legend").textContent = legend || "";
    draw();
  }
  // The time is in the tooltip: the text stays the same for the same view (so the
  // README's screenshot does not change with the machine's load).
  setStatus("ready", `${info.width}x${info.height}, ${st.view}`);
  $("status").title = `render time ${ms.join(" + ")} ms (an image from the cache keeps the time it took)`;
  if (reinspect && st.px !== null) inspect(st.px, st.py, panes[st.side ? 1 : 0].aa);
}

function fitZoom(c) { return Math.min(c.width / info.width, c.height / info.height); }
function zoomOf(c) { return st.zoom > 0 ? st.zoom : fitZoom(c); }
function zoomBy(k, at) {
  const c = panes[0].canvas;
  const z = zoomOf(c);
  const nz = Math.min(64, Math.max(0.05, z * k));
  if (at) { // keep the image point under the cursor where it is
    const [ix, iy] = toImage(c, at[0], at[1]);
    st.cx = ix - (at[0] - c.width / 2) / nz;
    st.cy = iy - (at[1] - c.height / 2) / nz;
  }
  st.zoom = nz;
  writeHash();
  draw();
}
function toImage(c, sx, sy) {
  const z = zoomOf(c);
  return [(sx - c.width / 2) / z + st.cx, (sy - c.height / 2) / z + st.cy];
}
function draw() {
  $("zoom-label").textContent = `${Math.round(zoomOf(panes[0].canvas) * 100) / 100}x`;
  for (const pane of panes) {
    const c = pane.canvas;
    if (c.parentElement.classList.contains("hidden")) continue;
    if (c.width !== c.clientWidth || c.height !== c.clientHeight) {
      c.width = c.clientWidth; c.height = c.clientHeight;
    }
    const g = c.getContext("2d");
    g.setTransform(1, 0, 0, 1, 0, 0);
    g.fillStyle = "#15171a"; g.fillRect(0, 0, c.width, c.height);
    if (!pane.bitmap) continue;
    const z = zoomOf(c);
    const ox = c.width / 2 - st.cx * z, oy = c.height / 2 - st.cy * z;
    g.imageSmoothingEnabled = false;
    g.drawImage(pane.bitmap, ox, oy, info.width * z, info.height * z);
    const [x0, y0] = toImage(c, 0, 0).map((v) => Math.max(0, Math.floor(v)));
    const [x1, y1] = toImage(c, c.width, c.height);
    const xe = Math.min(info.width, Math.ceil(x1)), ye = Math.min(info.height, Math.ceil(y1));
    const line = (style, width, pts) => {
      g.strokeStyle = style; g.lineWidth = width; g.beginPath();
      for (const [ax, ay, bx, by] of pts) { g.moveTo(ax, ay); g.lineTo(bx, by); }
      g.stroke();
    };
    const X = (x) => Math.round(ox + x * z) + 0.5, Y = (y) => Math.round(oy + y * z) + 0.5;
    if (z >= 4) { // pixel borders faint, quad borders darker
      const px = [], qd = [];
      for (let x = x0; x <= xe; x++) (x % 2 ? px : qd).push([X(x), Y(y0), X(x), Y(ye)]);
      for (let y = y0; y <= ye; y++) (y % 2 ? px : qd).push([X(x0), Y(y), X(xe), Y(y)]);
      line("rgba(0,0,0,0.25)", 1, px);
      line("rgba(0,0,0,0.7)", 1, qd);
      const t = info.tile_size, tl = [];
      for (let x = Math.ceil(x0 / t) * t; x <= xe; x += t) tl.push([X(x), Y(y0), X(x), Y(ye)]);
      for (let y = Math.ceil(y0 / t) * t; y <= ye; y += t) tl.push([X(x0), Y(y), X(xe), Y(y)]);
      line("rgba(255,150,40,0.9)", 2, tl);
    }
    if (st.px !== null) {
      const qx = st.px & ~1, qy = st.py & ~1;
      g.strokeStyle = "#ffe14d"; g.lineWidth = 2;
      g.strokeRect(ox + qx * z, oy + qy * z, 2 * z, 2 * z);
      g.strokeStyle = "#fff"; g.lineWidth = 1;
      g.strokeRect(ox + st.px * z + 0.5, oy + st.py * z + 0.5, Math.max(z - 1, 1), Math.max(z - 1, 1));
    }
  }
}
window.addEventListener("resize", draw);

// ---- mouse: click selects, drag moves the image, shift-drag orbits, wheel zooms ----
for (const pane of panes) {
  const c = pane.canvas;
  let down = null;
  c.addEventListener("mousedown", (e) => { down = { x: e.offsetX, y: e.offsetY, cx: st.cx, cy: st.cy, moved: false, shift: e.shiftKey }; });
  c.addEventListener("mousemove", (e) => {
    if (!down) return;
    const dx = e.offsetX - down.x, dy = e.offsetY - down.y;
    if (Math.abs(dx) + Math.abs(dy) > 3) down.moved = true;
    if (down.moved && !down.shift) {
      const z = zoomOf(c);
      if (st.zoom === 0) st.zoom = z;
      st.cx = down.cx - dx / z; st.cy = down.cy - dy / z;
      draw();
    }
  });
  window.addEventListener("mouseup", (e) => {
    if (!down) return;
    const d = down; down = null;
    if (!d.moved) {
      if (e.target !== c) return;
      const [ix, iy] = toImage(c, e.offsetX, e.offsetY).map(Math.floor);
      if (ix >= 0 && iy >= 0 && ix < info.width && iy < info.height) {
        st.px = ix; st.py = iy; writeHash(); draw();
        inspect(ix, iy, pane.aa);
      }
    } else if (d.shift) {
      orbit(-(e.offsetX - d.x) * 0.01, (e.offsetY - d.y) * 0.01);
      changed(true);
    } else {
      writeHash();
    }
  });
  c.addEventListener("wheel", (e) => { e.preventDefault(); zoomBy(e.deltaY < 0 ? 1.25 : 0.8, [e.offsetX, e.offsetY]); }, { passive: false });
}

// ---- the pixel's quad ----
const f = (v, p = 6) => (v === null || v === undefined ? "–" : typeof v === "number" ? (Number.isInteger(v) ? String(v) : v.toPrecision(p)) : String(v));
const fa = (a, p = 4) => a.map((v) => f(v, p)).join(", ");
const esc = (s) => String(s).replace(/[&<>"]/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" })[c]);
function role(l) { return l.live ? "live" : l.covered ? "depth-failed helper" : "helper"; }

// One pixel request at a time, as for images: the last click is answered.
let inspecting = false, pendingInspect = null;
async function inspect(x, y, aa) {
  if (inspecting) { pendingInspect = [x, y, aa]; return; }
  inspecting = true;
  try { await inspectNow(x, y, aa); } finally { inspecting = false; }
  if (pendingInspect) { const a = pendingInspect; pendingInspect = null; inspect(...a); }
}
async function inspectNow(x, y, aa) {
  const q = frameQuery(aa); q.delete("view"); q.delete("exposure");
  q.set("x", x); q.set("y", y);
  $("report").innerHTML = "<p>inspecting…</p>";
  document.body.dataset.inspect = "busy";
  let r;
  try {
    r = await fetch("/api/pixel?" + q);
  } catch (e) {
    $("report").innerHTML = `<p class="error">the server did not answer: ${esc(e)}</p>`;
    document.body.dataset.inspect = "error";
    return;
  }
  if (!r.ok) {
    $("report").innerHTML = `<p class="error">${esc(await r.text())}</p>`;
    document.body.dataset.inspect = "error";
    return;
  }
  report = await r.json();
  $("report").innerHTML = reportHtml(report, aa);
  document.body.dataset.inspect = "ready";
}

function reportHtml(rep, aa) {
  const [px, py] = rep.pixel, [qx, qy] = rep.quad;
  const me = (px & 1) + 2 * (py & 1);
  const qn = rep.quantity;
  let h = `<h3>pixel (${px}, ${py}): lane ${me} of the quad at (${qx}, ${qy})</h3>`;
  h += `<div>lanes 0 = TL, 1 = TR, 2 = BL, 3 = BR (the clicked one highlighted); live = covered and passed the depth test, helper = not covered, depth-failed helper = covered but failed the early depth test. Specular AA ${esc(aa)}; final colour ${fa(rep.final_color.slice(0, 3))}, depth ${f(rep.final_depth)}</div>`;
  if (rep.quads.length === 0) {
    return h + "<p>No triangle shaded this quad (background, or every lane failed the depth test).</p>";
  }
  h += `<h3>Triangles that shaded this quad, in submission order</h3><ol id="triangles">`;
  for (const rec of rep.quads) {
    h += `<li>object ${rec.object}, triangle ${rec.primitive_id}, ${rec.front_facing ? "front" : "back"} face, material ${rec.material}: this pixel ${role(rec.lanes[me])}</li>`;
  }
  h += "</ol>";
  rep.quads.forEach((rec, i) => {
    h += `<h3>quad ${i + 1} of ${rep.quads.length}: object ${rec.object}, triangle ${rec.primitive_id}; specular AA ${esc(rec.specular_aa)}${rec.glint_method ? ", glints " + esc(rec.glint_method) : ""}</h3>`;
    h += `<table class="lanes"><tr><th>lane</th><th>pixel</th><th>role</th><th>bary (perspective)</th><th>depth</th><th>uv</th><th>normal</th><th>${esc(qn)}</th><th>ddx fine</th><th>ddy fine</th><th>ddx coarse</th><th>ddy coarse</th>`;
    const lod = rec.lanes.some((l) => l.texture_lod), spec = rec.lanes.some((l) => l.specular), gl = rec.lanes.some((l) => l.glint_d !== null);
    if (lod) h += "<th>LOD: rho x, rho y, N, lambda</th>";
    if (spec) h += "<th>specular: h (t, b, n)</th><th>alpha² in (xx, xy, yy)</th><th>filtered</th>";
    if (gl) h += "<th>glint D</th>";
    h += "</tr>";
    rec.lanes.forEach((l, k) => {
      const r = role(l);
      h += `<tr class="${k === me ? "this-pixel" : ""}"><td>${k}</td><td>${l.pixel.join(", ")}</td><td class="role role-${r.replace(/ /g, "-")}">${r}</td>`;
      h += `<td>${fa(l.bary)}</td><td>${f(l.depth)}</td><td>${fa(l.uv)}</td><td>${fa(l.normal)}</td><td>${f(l.quantity, 5)}</td>`;
      h += `<td>${f(l.ddx_fine, 5)}</td><td>${f(l.ddy_fine, 5)}</td><td>${f(l.ddx_coarse, 5)}</td><td>${f(l.ddy_coarse, 5)}</td>`;
      if (lod) { const t = l.texture_lod; h += `<td>${t ? `${f(t.rho_x, 4)}, ${f(t.rho_y, 4)}, ${t.n}, ${f(t.lambda, 4)}` : "–"}</td>`; }
      if (spec) { const s = l.specular; h += s ? `<td>${fa(s.h)}</td><td>${fa(s.alpha2, 5)}</td><td>${fa(s.filtered, 5)}</td>` : "<td>–</td><td>–</td><td>–</td>"; }
      if (gl) h += `<td>${f(l.glint_d)}</td>`;
      h += "</tr>";
    });
    h += "</table>";
    // The differences the derivatives are made of, in f32 as the quad computes them.
    const v = rec.lanes.map((l) => l.quantity);
    const d = (a, b) => `v${a} − v${b} = ${f(v[a])} − ${f(v[b])} = ${f(Math.fround(v[a] - v[b]))}`;
    h += `<div class="diff">ddx_fine: lanes 0,1: ${d(1, 0)}; lanes 2,3: ${d(3, 2)}<br>`;
    h += `ddy_fine: lanes 0,2: ${d(2, 0)}; lanes 1,3: ${d(3, 1)}<br>`;
    h += `ddx_coarse (every lane): ${d(1, 0)}; ddy_coarse (every lane): ${d(2, 0)}</div>`;
    if (rec.trace) h += traceHtml(rec, me);
    const cells = rec.lanes[me].glint_cells;
    if (cells.length) {
      h += `<table class="cells"><tr><th>level</th><th>ix</th><th>iy</th><th>weight</th><th>expected N</th><th>p</th><th>count</th><th>D_c</th></tr>`;
      for (const c of cells) h += `<tr><td>${c.level}</td><td>${c.ix}</td><td>${c.iy}</td><td>${f(c.weight, 4)}</td><td>${f(c.expected, 4)}</td><td>${f(c.p, 4)}</td><td>${c.count}</td><td>${f(c.d, 4)}</td></tr>`;
      h += "</table>";
    }
  });
  return h;
}

// The material's own shader's named values on this quad: a row per value (in source
// order; a var after each store, a loop's values once per iteration), a column per lane.
function traceHtml(rec, me) {
  const t = rec.trace;
  let h = `<h3>shader trace: ${esc(rec.shader)} (${t.rows.length} values${t.truncated ? ", stopped at the limit" : ""}) <button class="edit-shader" data-material="${rec.material}">edit the shader</button></h3>`;
  h += `<div class="legend">dimmed: the lane did not run the statement (outside the execution mask); <span class="trace-helper">pink</span>: a helper lane (not live, or discarded)</div>`;
  h += `<table class="trace" id="trace-${rec.object}-${rec.primitive_id}"><tr><th>line</th><th>kind</th><th>name</th><th>type</th>`;
  rec.lanes.forEach((l, k) => { h += `<th class="${k === me ? "this-pixel" : ""}">lane ${k}${l.live ? "" : " (helper)"}</th>`; });
  h += "</tr>";
  const boolish = (ty) => /bool/.test(ty);
  const one = (v, ty) => (v === null ? "non-finite" : boolish(ty) ? String(v !== 0) : f(v, 4));
  for (const r of t.rows) {
    h += `<tr data-name="${esc(r.name)}" data-line="${r.line}"><td>${r.line}</td><td>${esc(r.kind)}</td><td class="name">${esc(r.name)}</td><td class="name" title="${esc(r.ty)}">${esc(r.ty.length > 24 ? r.ty.slice(0, 22) + "…" : r.ty)}</td>`;
    r.lanes.forEach((v, k) => {
      const cls = [r.active[k] ? "" : "trace-off", r.helper[k] ? "trace-helper" : "", k === me ? "this-pixel" : ""].join(" ").trim();
      const txt = v.length === 1 ? one(v[0], r.ty) : `(${v.map((x) => one(x, r.ty)).join(", ")})`;
      h += `<td class="${cls}">${txt}</td>`;
    });
    h += "</tr>";
  }
  return h + "</table>";
}

// ---- the shader editor: the page's text replaces the file in the server (never
// written); naga's errors are shown at their line ----
async function openEditor(material) {
  const r = await fetch(`/api/shader?material=${material}`);
  if (!r.ok) { $("shader-error").textContent = await r.text(); return; }
  const s = await r.json();
  $("editor").dataset.material = material;
  $("editor-title").textContent = `${s.file} (material ${material})`;
  $("shader-source").value = s.source;
  $("shader-error").textContent = "";
  $("shader-status").textContent = "";
  $("editor").classList.remove("hidden");
  document.body.dataset.shader = "open";
}
async function runShader() {
  const m = $("editor").dataset.material, ta = $("shader-source");
  $("shader-status").textContent = "compiling…";
  const r = await fetch(`/api/shader?material=${m}`, { method: "POST", body: ta.value });
  if (r.status === 422) {
    const e = await r.json();
    $("shader-status").textContent = "";
    $("shader-error").textContent = (e.line ? `line ${e.line}${e.column ? `, column ${e.column}` : ""}: ` : "") + e.message;
    if (e.line) { // select the line the error is at
      const lines = ta.value.split("\n");
      const start = lines.slice(0, e.line - 1).reduce((n, l) => n + l.length + 1, 0);
      ta.focus();
      ta.setSelectionRange(start, start + (lines[e.line - 1] || "").length);
    }
    document.body.dataset.shader = "error";
    return;
  }
  if (!r.ok) { $("shader-error").textContent = await r.text(); document.body.dataset.shader = "error"; return; }
  $("shader-error").textContent = "";
  $("shader-status").textContent = "compiled: drawing with it";
  document.body.dataset.shader = "ok";
  load(true);
}
$("report").addEventListener("click", (ev) => {
  const b = ev.target.closest("button.edit-shader");
  if (b) openEditor(b.dataset.material);
});
$("shader-run").addEventListener("click", runShader);

// ---- for tests: a hash of the pixels of a pane's current image ----
window.quadraster = {
  imageHash(i = 0) {
    const b = panes[i].bitmap;
    if (!b) return null;
    const c = new OffscreenCanvas(b.width, b.height);
    const g = c.getContext("2d");
    g.drawImage(b, 0, 0);
    const d = g.getImageData(0, 0, b.width, b.height).data;
    let h = 2166136261;
    for (let k = 0; k < d.length; k++) h = Math.imul(h ^ d[k], 16777619) >>> 0;
    return h;
  },
};

(async function start() {
  try {
    info = await (await fetch("/api/info")).json();
  } catch (e) {
    setStatus("error", `cannot reach the server: ${e}`);
    return;
  }
  $("title").textContent = `quadraster: ${info.scene}`;
  readHash();
  syncControls();
  writeHash();
  window.addEventListener("hashchange", () => { readHash(); syncControls(); load(true); });
  load(true);
})();
