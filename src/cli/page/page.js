"use strict";
// The cyclify results page: the summary, the table of every clip (sortable, filterable, its
// small pictures drawn as rows come into view) and each clip's detail (its figures for every
// method, larger plots and an animated preview, loaded from the detail folder on demand).
(function () {
  const DATA = JSON.parse(document.getElementById("cyclify-data").textContent);
  const ROWS = DATA.rows;
  const METHODS = DATA.methods;
  const SVGNS = "http://www.w3.org/2000/svg";
  const VERDICT_ORDER = { error: 0, missed: 1, met: 2 };
  const details = new Map(); // id -> detail data, once loaded
  const waiting = new Map(); // id -> callbacks waiting for the detail file

  const el = (tag, attrs, text) => {
    const e = document.createElement(tag);
    for (const k in attrs || {}) e.setAttribute(k, attrs[k]);
    if (text !== undefined) e.textContent = text;
    return e;
  };
  const esc = (s) => String(s).replace(/[&<>"']/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;" })[c]);
  const fmt = (v, d) => (v === null || v === undefined || Number.isNaN(v) ? "–" : Number(v).toFixed(d));

  // Pictures are base64 of signed bytes (hundredths of body height) or of little-endian i16
  // (thousandths).
  function bytes(b64) {
    const s = atob(b64 || "");
    const out = new Float32Array(s.length);
    for (let i = 0; i < s.length; i++) {
      const v = s.charCodeAt(i);
      out[i] = (v > 127 ? v - 256 : v) / 100;
    }
    return out;
  }
  function shorts(b64) {
    const s = atob(b64 || "");
    const out = new Float32Array(s.length >> 1);
    for (let i = 0; i < out.length; i++) {
      let v = s.charCodeAt(2 * i) | (s.charCodeAt(2 * i + 1) << 8);
      if (v > 32767) v -= 65536;
      out[i] = v / 1000;
    }
    return out;
  }

  // ---- columns -------------------------------------------------------------------------
  const fig = (r, i) => (r.f ? r.f[i] : null);
  const COLUMNS = [
    { key: "verdict", label: "Verdict", get: (r) => VERDICT_ORDER[r.v], cell: (r) => `<span class="badge ${r.v}">${r.v}</span>` },
    { key: "name", label: "Clip", get: (r) => r.n.toLowerCase(), cell: (r) => `${esc(r.n)}${r.h ? ' <span class="muted" title="events and settings edited by hand in the editor">✎</span>' : ""}<small>${esc(r.e || (r.x && r.x.length ? r.x.join(", ") : ""))}</small>`, cls: "name" },
    { key: "class", label: "Class", get: (r) => r.c || "" , cell: (r) => esc(r.c || "–") },
    { key: "method", label: "Method", get: (r) => r.m || "", cell: (r) => esc(r.m || "–") },
    { key: "step", label: "Step", num: 0, limit: (r) => (r.c === "gait" ? 1.3 : 1.6), title: "pose change across the seam over the median step inside the loop (about 1 for a perfect loop)" },
    { key: "accel", label: "Accel", num: 1, limit: (r) => (r.c === "gait" ? 1.5 : 2.0), title: "second difference at the seam over the 95th percentile inside" },
    { key: "pop", label: "Pop", num: 2, limit: () => 1.6, title: "largest pose change anywhere in the loop over the take's 99th percentile" },
    { key: "posedev", label: "Pose dev. %", num: 3, limit: (r) => (r.c === "gait" ? 3 : 5), title: "mean distance to the nearest pose of the take, percent of body height" },
    { key: "skate", label: "Skate ×", num: 4, limit: () => 1.25, title: "foot skate over the original's" },
    { key: "turn", label: "Turn °", num: 5, limit: () => 25, abs: true, title: "heading change added per loop" },
    { key: "length", label: "Length s", get: (r) => (r.d === undefined ? -1 : r.d), cell: (r) => (r.d === undefined ? "–" : fmt(r.d, 2)), cls: "num" },
    { key: "curve", label: "Foot distance", cell: () => "", cls: "pic-curve", title: "foot distance around the seam: red the raw cut, blue the loop" },
    { key: "strip", label: "Poses at the seam", cell: () => "", cls: "pic-strip", title: "poses either side of the seam (the line): above the raw cut, below the loop" },
  ];
  for (const c of COLUMNS) {
    if (c.num !== undefined) {
      c.get = (r) => { const v = fig(r, c.num); return v === null || v === undefined ? -Infinity : c.abs ? Math.abs(v) : v; };
      c.cls = "num";
      c.cell = (r) => {
        const v = fig(r, c.num);
        if (v === null || v === undefined) return "–";
        const bad = (c.abs ? Math.abs(v) : v) > c.limit(r);
        return `<span class="${bad ? "badv" : ""}">${fmt(v, c.num === 5 ? 1 : 2)}</span>`;
      };
    }
  }

  // ---- summary -------------------------------------------------------------------------
  function summary() {
    const s = document.getElementById("summary");
    const loops = ROWS.filter((r) => r.v !== "error");
    const met = loops.filter((r) => r.v === "met");
    const errors = ROWS.filter((r) => r.v === "error");
    const missed = ROWS.filter((r) => r.v === "missed");
    const byClass = (list, c) => list.filter((r) => r.c === c).length;
    let html = `<div class="card"><div class="big" id="s-met">${met.length} of ${loops.length}</div>loops meet the whole bar<br>`;
    html += `<span class="muted">gait ${byClass(met, "gait")} of ${byClass(loops, "gait")}, other ${byClass(met, "other")} of ${byClass(loops, "other")}</span><br>`;
    html += `${missed.length} written missing it, ${errors.length} could not be read</div>`;
    // Per method: how many of its loops meet the bar, per class.
    html += `<div class="card"><h2>Meeting the bar, per method</h2><table class="small" id="s-methods"><tr><th>method</th><th>gait</th><th>other</th><th>all</th></tr>`;
    const cls = ["gait", "other"];
    const nClass = cls.map((c) => byClass(loops, c));
    html += `<tr><td><b>written</b></td>${cls.map((c, i) => `<td>${byClass(met, c)}/${nClass[i]}</td>`).join("")}<td>${met.length}/${loops.length}</td></tr>`;
    METHODS.forEach((m, k) => {
      if (m === "auto") return;
      const ok = loops.filter((r) => r.ms && r.ms[k] === "y");
      html += `<tr><td>${m}</td>${cls.map((c, i) => `<td>${byClass(ok, c)}/${nClass[i]}</td>`).join("")}<td>${ok.length}/${loops.length}</td></tr>`;
    });
    html += `</table></div>`;
    // Auto's choices.
    const chosen = {};
    for (const r of loops) chosen[r.m] = (chosen[r.m] || 0) + 1;
    const order = Object.keys(chosen).sort((a, b) => chosen[b] - chosen[a]);
    html += `<div class="card"><h2>Methods written</h2><table class="small">${order.map((m) => `<tr><td>${esc(m)}</td><td>${chosen[m]}</td></tr>`).join("")}</table></div>`;
    // The worst figures.
    const worst = (i, label) => {
      const list = loops.filter((r) => r.f && r.f[i] !== null).sort((a, b) => Math.abs(b.f[i]) - Math.abs(a.f[i])).slice(0, 3);
      return `<tr><td>${label}</td><td>${list.map((r) => `<a href="#clip=${r.id}">${esc(r.n)}</a> ${fmt(r.f[i], 2)}`).join("<br>")}</td></tr>`;
    };
    html += `<div class="card"><h2>Worst figures</h2><table class="small">${worst(0, "step")}${worst(2, "pop")}${worst(3, "pose dev. %")}${worst(5, "turn °")}</table></div>`;
    // The failures first.
    const fails = errors.concat(missed);
    if (fails.length) {
      html += `<div class="card"><h2>Failures (${fails.length})</h2><ol id="failures">${fails
        .map((r) => `<li><a href="#clip=${r.id}">${esc(r.n)}</a>: <span class="muted">${esc(r.e || (r.x || []).join(", "))}</span></li>`)
        .join("")}</ol></div>`;
    }
    s.innerHTML = html;
  }

  // ---- the table ----------------------------------------------------------------------
  // Rows are made when first shown and kept (their pictures with them). A change of order or
  // filter shows the first rows at once; the rest are added as the table is scrolled towards
  // its end, so that the page answers at once however many clips it holds.
  let tbody = document.getElementById("rows");
  const sentinel = document.getElementById("more");
  const made = new Array(ROWS.length);
  let order = ROWS.map((_, i) => i);
  let sortKey = "verdict";
  let sortDir = 1;
  let at = 0;
  let io = null;
  const FIRST = 100, SLICE = 200;
  function rowHtml(i) {
    const r = ROWS[i];
    let h = `<tr data-i="${i}" data-id="${r.id}" data-verdict="${r.v}" tabindex="0">`;
    for (const c of COLUMNS) h += `<td class="${c.cls || ""}">${c.cell(r)}</td>`;
    return h + "</tr>";
  }
  const scratchBody = document.createElement("tbody");
  function rowsFor(indices) {
    const missing = indices.filter((i) => !made[i]);
    if (missing.length) {
      scratchBody.innerHTML = missing.map(rowHtml).join("");
      const fresh = Array.from(scratchBody.children);
      fresh.forEach((tr, k) => {
        made[missing[k]] = tr;
        tr.querySelectorAll(".badv").forEach((x) => x.parentElement.classList.add("bad"));
        if (io) io.observe(tr);
      });
    }
    const frag = document.createDocumentFragment();
    for (const i of indices) frag.appendChild(made[i]);
    return frag;
  }
  function append(n) {
    if (at >= order.length) return;
    tbody.appendChild(rowsFor(order.slice(at, at + n)));
    at = Math.min(at + n, order.length);
    document.body.dataset.complete = at >= order.length ? "1" : "0";
    sentinel.textContent = at >= order.length ? "" : `${order.length - at} more clips below: scroll on`;
  }
  // Adds rows while the end of the table is within two screens of the view.
  function fill() {
    while (at < order.length && sentinel.getBoundingClientRect().top < 2 * window.innerHeight) append(SLICE);
  }
  function render() {
    // A new body replaces the old one in one step (cheaper than taking thousands of rows out).
    const body = document.createElement("tbody");
    body.id = "rows";
    tbody.replaceWith(body);
    tbody = body;
    at = 0;
    append(FIRST);
    if (at >= order.length) document.body.dataset.complete = "1";
    document.getElementById("count").textContent = `showing ${order.length} of ${ROWS.length} clips`;
    requestAnimationFrame(fill);
  }
  function buildTable() {
    const head = document.getElementById("head");
    for (const c of COLUMNS) {
      const th = el("th", { "data-key": c.key, class: "col-" + c.key }, c.label);
      if (c.title) th.title = c.title;
      if (c.get) {
        th.classList.add("sortable");
        th.tabIndex = 0;
        th.setAttribute("aria-sort", "none");
        const go = () => sortBy(c.key, sortKey === c.key ? -sortDir : 1);
        th.addEventListener("click", go);
        th.addEventListener("keydown", (e) => { if (e.key === "Enter") go(); });
      }
      head.appendChild(th);
    }
    const table = document.getElementById("clips");
    table.addEventListener("click", (e) => {
      const tr = e.target.closest("tbody tr");
      if (tr && !e.target.closest("a")) openDetail(ROWS[+tr.dataset.i].id);
    });
    table.addEventListener("keydown", (e) => {
      const tr = e.target.closest("tbody tr");
      if (tr && e.key === "Enter") openDetail(ROWS[+tr.dataset.i].id);
    });
    const methods = document.getElementById("f-method");
    for (const m of METHODS) if (m !== "auto") methods.appendChild(el("option", { value: m }, m));
    if ("IntersectionObserver" in window) {
      io = new IntersectionObserver((items) => {
        for (const it of items) if (it.isIntersecting) { drawRowPictures(it.target); io.unobserve(it.target); }
      }, { rootMargin: "300px 0px" });
    }
  }

  // The rows in the order of the sort, those the filters keep.
  function update() {
    const col = COLUMNS.find((c) => c.key === sortKey);
    const v = document.getElementById("f-verdict").value;
    const c = document.getElementById("f-class").value;
    const m = document.getElementById("f-method").value;
    const t = document.getElementById("f-text").value.trim().toLowerCase();
    const keep = (r) =>
      (!v || (v === "fail" ? r.v !== "met" : r.v === v)) &&
      (!c || r.c === c) &&
      (!m || r.m === m) &&
      (!t || (r.n + " " + (r.r || "") + " " + (r.e || "") + " " + (r.x || []).join(" ")).toLowerCase().includes(t));
    const keyed = [];
    ROWS.forEach((r, i) => { if (keep(r)) keyed.push({ i, k: col.get(r), n: r.n }); });
    const dir = sortDir;
    keyed.sort((a, b) => (a.k < b.k ? -dir : a.k > b.k ? dir : a.n < b.n ? -1 : a.n > b.n ? 1 : 0));
    order = keyed.map((x) => x.i);
    render();
  }
  function sortBy(key, dir) {
    const col = COLUMNS.find((c) => c.key === key);
    if (!col || !col.get) return;
    sortKey = key;
    sortDir = dir;
    document.querySelectorAll("#head th").forEach((th) => {
      if (th.classList.contains("sortable")) th.setAttribute("aria-sort", th.dataset.key === key ? (dir > 0 ? "ascending" : "descending") : "none");
    });
    update();
  }
  const applyFilters = update;

  // ---- small pictures, drawn as rows come into view ---------------------------------
  function path(values, x0, dx, y0, sy) {
    let d = "";
    for (let i = 0; i < values.length; i++) d += (i ? "L" : "M") + (x0 + i * dx).toFixed(1) + "," + (y0 - values[i] * sy).toFixed(1);
    return d;
  }
  function curveSvg(before, after, seam, w, h) {
    const n = Math.max(before.length, after.length, 2);
    let hi = 0.05;
    for (const v of before) hi = Math.max(hi, v);
    for (const v of after) hi = Math.max(hi, v);
    const dx = w / (n - 1), sy = (h - 6) / hi;
    const sx = (seam - 0.5) * dx;
    return `<svg class="pic" xmlns="${SVGNS}" width="${w}" height="${h}" viewBox="0 0 ${w} ${h}" role="img" aria-label="foot distance around the seam">` +
      `<line x1="${sx}" y1="0" x2="${sx}" y2="${h}" stroke="#999" stroke-dasharray="2,2"/>` +
      `<path d="${path(before, 0, dx, h - 3, sy)}" fill="none" stroke="var(--before)" stroke-width="1.3"/>` +
      `<path d="${path(after, 0, dx, h - 3, sy)}" fill="none" stroke="var(--after)" stroke-width="1.3"/></svg>`;
  }
  // Poses as stick figures: `values` holds (forward, up) per joint, pose after pose.
  function figurePath(values, offset, joints, bones, cx, base, scale) {
    let d = "";
    for (let j = 0; j < joints; j++) {
      const p = bones[j];
      if (p < 0) continue;
      const x1 = cx + values[offset + 2 * p] * scale, y1 = base - values[offset + 2 * p + 1] * scale;
      const x2 = cx + values[offset + 2 * j] * scale, y2 = base - values[offset + 2 * j + 1] * scale;
      d += `M${x1.toFixed(1)},${y1.toFixed(1)}L${x2.toFixed(1)},${y2.toFixed(1)}`;
    }
    return d;
  }
  function stripSvg(values, bones, w, h, color, label) {
    const joints = bones.length;
    if (!joints) return "";
    const poses = Math.floor(values.length / (2 * joints));
    let lo = Infinity, hi = -Infinity;
    for (let i = 1; i < values.length; i += 2) { lo = Math.min(lo, values[i]); hi = Math.max(hi, values[i]); }
    const scale = (h - 4) / Math.max(hi - lo, 0.2);
    const cell = w / poses;
    let d = "";
    for (let k = 0; k < poses; k++) d += figurePath(values, k * 2 * joints, joints, bones, (k + 0.5) * cell, h - 2 + lo * scale, scale);
    const sx = (poses / 2) * cell;
    return `<svg class="pic" xmlns="${SVGNS}" width="${w}" height="${h}" viewBox="0 0 ${w} ${h}" role="img" aria-label="${label}">` +
      `<line x1="${sx}" y1="0" x2="${sx}" y2="${h}" stroke="#999" stroke-dasharray="2,2"/>` +
      `<path d="${d}" fill="none" stroke="${color}" stroke-width="1.2" stroke-linecap="round"/></svg>`;
  }
  function drawRowPictures(tr) {
    if (tr.dataset.drawn) return;
    tr.dataset.drawn = "1";
    const r = ROWS[+tr.dataset.i];
    if (!r.p || !r.p.bones || !r.p.bones.length) return;
    const p = r.p;
    tr.querySelector(".pic-curve").innerHTML = curveSvg(bytes(p.curve_before), bytes(p.curve_after), p.curve_seam, 120, 60);
    tr.querySelector(".pic-strip").innerHTML =
      stripSvg(bytes(p.strip_before), p.bones, 150, 38, "var(--before)", "poses at the seam, raw cut") +
      stripSvg(bytes(p.strip_after), p.bones, 150, 38, "var(--after)", "poses at the seam, loop");
  }
  // ---- the detail ---------------------------------------------------------------------
  window.cyclifyDetail = function (id, data) {
    details.set(id, data);
    for (const f of waiting.get(id) || []) f(data);
    waiting.delete(id);
  };
  function loadDetail(id, done) {
    if (details.has(id)) return done(details.get(id));
    if (waiting.has(id)) return waiting.get(id).push(done);
    waiting.set(id, [done]);
    const s = document.createElement("script");
    s.src = encodeURI(DATA.details) + "/" + id + ".js";
    s.onerror = () => { waiting.delete(id); done(null); };
    document.head.appendChild(s);
  }
  let animation = null;
  function stopAnimation() { if (animation) cancelAnimationFrame(animation); animation = null; }

  function plotSvg(series, seams, step, w, h, label, unit) {
    let hi = 1e-6;
    let n = 2;
    for (const s of series) { for (const v of s.values) hi = Math.max(hi, v); n = Math.max(n, s.values.length); }
    const pad = 30, dx = (w - pad - 8) / (n - 1), sy = (h - 24) / hi;
    let out = `<svg class="pic" xmlns="${SVGNS}" width="${w}" height="${h}" role="img" aria-label="${label}">`;
    out += `<line x1="${pad}" y1="${h - 16}" x2="${w - 8}" y2="${h - 16}" stroke="#bbb"/>`;
    out += `<text x="2" y="12" font-size="10" fill="#666">${fmt(hi, 2)}${unit}</text><text x="2" y="${h - 16}" font-size="10" fill="#666">0</text>`;
    for (const s of seams) out += `<line x1="${pad + (s - 0.5) * dx}" y1="4" x2="${pad + (s - 0.5) * dx}" y2="${h - 16}" stroke="#999" stroke-dasharray="3,3"/><text x="${pad + (s - 0.5) * dx + 3}" y="12" font-size="10" fill="#666">seam</text>`;
    for (const s of series) out += `<path d="${path(s.values, pad, dx, h - 16, sy)}" fill="none" stroke="${s.color}" stroke-width="1.5"/>`;
    out += `<text x="${pad}" y="${h - 3}" font-size="10" fill="#666">two plays, ${fmt(step * (n - 1), 2)} s</text></svg>`;
    return out;
  }

  function figureRow(name, f, chosen, row) {
    if (!f) return "";
    const lim = (v, limit, abs) => (v !== null && (abs ? Math.abs(v) : v) > limit ? ' class="bad"' : "");
    const gait = f.class === "gait";
    const skate = f.skate0 > 0 ? f.skate / Math.max(f.skate0, 2e-5) : 0;
    return `<tr class="${chosen ? "chosen" : ""}"><td>${esc(name)}</td>` +
      `<td${lim(f.step, gait ? 1.3 : 1.6)}>${fmt(f.step, 2)}</td><td${lim(f.accel, gait ? 1.5 : 2)}>${fmt(f.accel, 2)}</td>` +
      `<td>${fmt(f.jointstep, 2)}</td><td>${fmt(f.deviation, 2)}</td><td${lim(skate, 1.25)}>${fmt(f.skate, 3)}/${fmt(f.skate0, 3)}</td>` +
      `<td>${fmt(100 * f.range, 0)}%</td><td>${fmt(f.delta, 2)}</td><td>${fmt(f.yaw, 1)}</td>` +
      `<td${lim(f.pop, 1.6)}>${fmt(f.pop, 2)}</td><td>${fmt(f.iaccel, 2)}</td><td${lim(f.turn, 25, true)}>${fmt(f.turn, 1)}</td>` +
      `<td>${f.lateral === null || f.lateral === undefined ? "–" : fmt(f.lateral, 1) + "/" + fmt(f.lateral0, 1)}</td>` +
      `<td${lim(f.posedev, gait ? 3 : 5)}>${fmt(f.posedev, 2)}</td><td>${f.bar ? "yes" : "no"}</td></tr>` +
      (row ? "" : "");
  }

  function openDetail(id) {
    const i = ROWS.findIndex((r) => r.id === id);
    if (i < 0) return;
    const r = ROWS[i];
    if (location.hash !== "#clip=" + id) history.replaceState(null, "", "#clip=" + id);
    stopAnimation();
    const body = document.getElementById("d-body");
    const links = [];
    if (r.i) links.push(`<a href="${esc(r.i)}" id="d-input">open the clip</a>`);
    if (r.o) links.push(`<a href="${esc(r.o)}" id="d-output">open the loop</a>`);
    let html = `<h2 id="d-title">${esc(r.n)} <span class="badge ${r.v}">${r.v}</span></h2><div class="links">${links.join("")}</div>`;
    if (r.v === "error") {
      html += `<p class="reason">${esc(r.e)}</p>`;
      body.innerHTML = html;
      show();
      return;
    }
    html += `<p class="muted">${esc(r.c)} motion · ${r.fr} frames at ${fmt(r.fps, 1)} fps (${fmt(r.d, 2)} s) · cycle ${fmt(r.cy[0], 3)}..${fmt(r.cy[1], 3)} s · method <b>${esc(r.m)}</b></p>`;
    html += `<p class="reason" id="d-reason"><b>Why ${esc(r.m)}:</b> ${esc(r.r)}</p>`;
    if (r.x && r.x.length) html += `<p><b>Misses the bar:</b> ${esc(r.x.join(", "))}</p>`;
    html += `<div class="row"><div class="preview"><canvas id="d-loop" width="300" height="300" aria-label="the loop played across the seam"></canvas><br><span class="legend"><span class="a">■</span> the loop (${esc(r.m)}), <span id="d-loop-play">play 1</span></span></div>`;
    html += `<div class="preview"><canvas id="d-raw" width="300" height="300" aria-label="the raw cut played across the seam"></canvas><br><span class="legend"><span class="b">■</span> the raw cut, <span id="d-raw-play">play 1</span></span></div>`;
    html += `<div><h3>Poses at the seam</h3>${stripSvg(bytes(r.p.strip_before), r.p.bones, 420, 110, "var(--before)", "poses at the seam, raw cut")}<br>${stripSvg(bytes(r.p.strip_after), r.p.bones, 420, 110, "var(--after)", "poses at the seam, loop")}<div class="legend">every ${r.p.strip_step} frames; the line is the seam</div></div></div>`;
    html += `<div id="d-plots" class="row"><span class="muted">loading the detail…</span></div>`;
    html += `<h3>Every method</h3><div id="d-methods"><span class="muted">loading…</span></div>`;
    html += `<h3>The command that makes this loop</h3><pre class="cmd" id="d-cmd">${esc(r.cmd)}</pre><button id="d-copy">Copy</button>`;
    body.innerHTML = html;
    document.getElementById("d-copy").onclick = () => navigator.clipboard && navigator.clipboard.writeText(r.cmd).catch(() => {});
    show();
    loadDetail(id, (d) => {
      if (document.getElementById("d-title") === null || ROWS[i].id !== id || location.hash !== "#clip=" + id) return;
      if (!d) {
        document.getElementById("d-plots").innerHTML = `<span class="muted">The detail file ${esc(DATA.details)}/${id}.js is missing.</span>`;
        document.getElementById("d-methods").textContent = "";
        return;
      }
      const p = d.pictures;
      if (p) {
        document.getElementById("d-plots").innerHTML =
          `<div><h3>Foot distance (body heights)</h3>${plotSvg([{ values: p.distance_before, color: "var(--before)" }], [p.seam_before], p.plot_step_secs_before, 500, 150, "foot distance, raw cut", "")}<br>` +
          `${plotSvg([{ values: p.distance_after, color: "var(--after)" }], [p.seam_after], p.plot_step_secs_after, 500, 150, "foot distance, loop", "")}</div>` +
          `<div><h3>Pose change per frame (body heights)</h3>${plotSvg([{ values: p.change_before, color: "var(--before)" }], [p.seam_before], p.plot_step_secs_before, 500, 150, "pose change, raw cut", "")}<br>` +
          `${plotSvg([{ values: p.change_after, color: "var(--after)" }], [p.seam_after], p.plot_step_secs_after, 500, 150, "pose change, loop", "")}</div>`;
        startPreview(p);
      }
      let t = `<table class="methods"><tr><th>method</th><th>step</th><th>accel</th><th>jointstep</th><th>deviation %</th><th>skate/orig</th><th>range</th><th>delta</th><th>yaw °</th><th>pop</th><th>iaccel</th><th>turn °</th><th>lateral</th><th>posedev %</th><th>bar</th></tr>`;
      t += figureRow("before (raw)", d.before, false);
      for (const m of d.methods) {
        if (m.figures) t += figureRow(m.method, m.figures, m.method === r.m);
        else t += `<tr><td>${esc(m.method)}</td><td colspan="14" class="muted" style="text-align:left">not applicable: ${esc(m.error)}</td></tr>`;
      }
      t += `</table><p class="muted">category scores: mirror ${fmt(d.category.mirror, 3)}, reverse ${fmt(d.category.reverse, 3)}; ${d.candidates} cycle candidates</p>`;
      document.getElementById("d-methods").innerHTML = t;
    });
  }

  // The loop and the raw cut, each played over and over: every wrap is the seam.
  function startPreview(p) {
    const bones = p.bones;
    const sets = [
      { canvas: document.getElementById("d-loop"), label: document.getElementById("d-loop-play"), v: shorts(p.preview_after), fps: p.preview_fps_after, color: "#1f6feb" },
      { canvas: document.getElementById("d-raw"), label: document.getElementById("d-raw-play"), v: shorts(p.preview_before), fps: p.preview_fps_before, color: "#d9534f" },
    ];
    const joints = bones.length;
    let lo = Infinity, hi = -Infinity, xr = 0;
    for (const s of sets) {
      s.frames = Math.floor(s.v.length / (2 * joints));
      for (let i = 0; i < s.v.length; i += 2) { xr = Math.max(xr, Math.abs(s.v[i])); lo = Math.min(lo, s.v[i + 1]); hi = Math.max(hi, s.v[i + 1]); }
    }
    const t0 = performance.now();
    const frame = (now) => {
      if (!document.body.contains(sets[0].canvas)) return;
      const t = (now - t0) / 1000;
      for (const s of sets) {
        if (!s.frames) continue;
        const ctx = s.canvas.getContext("2d");
        const W = s.canvas.width, H = s.canvas.height;
        const scale = Math.min((H - 40) / Math.max(hi - lo, 0.2), (W - 20) / Math.max(2 * xr, 0.2));
        const k = Math.floor(t * s.fps);
        const f = k % s.frames;
        const play = Math.floor(k / s.frames) + 1;
        ctx.clearRect(0, 0, W, H);
        const base = H - 20 + lo * scale;
        ctx.strokeStyle = "#ccc";
        ctx.beginPath(); ctx.moveTo(10, H - 20); ctx.lineTo(W - 10, H - 20); ctx.stroke();
        // The frames just after a wrap are marked: that is where the seam passes.
        if (f < Math.max(2, s.fps * 0.12)) { ctx.fillStyle = "#888"; ctx.font = "12px sans-serif"; ctx.fillText("seam", 10, 16); }
        ctx.strokeStyle = s.color; ctx.lineWidth = 2.5; ctx.lineCap = "round";
        ctx.beginPath();
        const o = f * 2 * joints;
        for (let j = 0; j < joints; j++) {
          const q = bones[j];
          if (q < 0) continue;
          ctx.moveTo(W / 2 + s.v[o + 2 * q] * scale, base - s.v[o + 2 * q + 1] * scale);
          ctx.lineTo(W / 2 + s.v[o + 2 * j] * scale, base - s.v[o + 2 * j + 1] * scale);
        }
        ctx.stroke();
        s.label.textContent = `play ${play}, frame ${f + 1} of ${s.frames}`;
      }
      animation = requestAnimationFrame(frame);
    };
    animation = requestAnimationFrame(frame);
  }

  function show() {
    const d = document.getElementById("detail");
    d.hidden = false;
    document.getElementById("d-close").focus();
  }
  function closeDetail() {
    stopAnimation();
    document.getElementById("detail").hidden = true;
    document.getElementById("d-body").innerHTML = "";
    if (location.hash) history.replaceState(null, "", location.pathname + location.search);
  }
  function fromHash() {
    const m = /^#clip=([0-9a-f]+)$/.exec(location.hash);
    if (m) openDetail(m[1]);
    else if (!document.getElementById("detail").hidden) closeDetail();
  }

  // ---- start ---------------------------------------------------------------------------
  document.getElementById("title").textContent = DATA.title;
  const h = DATA.header || {};
  document.getElementById("subtitle").textContent =
    `${ROWS.length} clips · cyclify ${h.version || ""}` + (h.kind === "batch" ? ` · loops beside this page, manifest ${h.manifest}` : " · report (no loops written)");
  summary();
  buildTable();
  sortBy(sortKey, sortDir);
  for (const id of ["f-verdict", "f-class", "f-method"]) document.getElementById(id).addEventListener("change", applyFilters);
  document.getElementById("f-text").addEventListener("input", applyFilters);
  window.addEventListener("scroll", fill, { passive: true });
  window.addEventListener("resize", fill);
  document.getElementById("d-close").addEventListener("click", closeDetail);
  document.getElementById("detail").addEventListener("click", (e) => { if (e.target.id === "detail") closeDetail(); });
  document.addEventListener("keydown", (e) => { if (e.key === "Escape" && !document.getElementById("detail").hidden) closeDetail(); });
  window.addEventListener("hashchange", fromHash);
  fromHash();
  window.cyclifyReady = performance.now();
  document.body.dataset.ready = "1";
})();
