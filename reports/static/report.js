// The report's viewer: colours the float maps Python computed, zoom/pan synced per scene,
// exposure, hover read-out, key flipping. Text from data goes into the page as textContent only.
(function () {
  "use strict";
  const B = (window.BENCH = { scenes: {}, colourMaps: null, exposure: 0, active: null, ready: false });
  const COLS = ["mean", "var", "err", "sig", "flip"];
  const COL_NAMES = ["Mean", "Variance", "Relative error", "Significant bias", "FLIP"];
  B.addScene = function (i, data) { B.scenes[i] = data; };

  function decode(b64, Type) {
    const bin = atob(b64), u = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) u[i] = bin.charCodeAt(i);
    return new Type(u.buffer);
  }
  const HALF = new Float32Array(65536);  // IEEE 754 binary16 -> float, all 2^16 values
  for (let h = 0; h < 65536; h++) {
    const sgn = h & 0x8000 ? -1 : 1, e = (h >> 10) & 31, f = h & 1023;
    HALF[h] = e === 0 ? sgn * Math.pow(2, -24) * f : e === 31 ? (f ? NaN : sgn * Infinity) : sgn * Math.pow(2, e - 15) * (1 + f / 1024);
  }
  function half(b64, scale, log10) {
    const raw = decode(b64, Uint16Array), out = new Float32Array(raw.length);
    for (let i = 0; i < raw.length; i++) out[i] = log10 ? Math.pow(10, HALF[raw[i]]) : HALF[raw[i]] * scale;
    return out;
  }
  function arrays(d, row) {  // decoded once, on first use
    if (!row._a) {
      if (row.ref !== undefined && !d._refs) d._refs = [];
      if (row.ref !== undefined && !d._refs[row.ref]) d._refs[row.ref] = decode(d.refs[row.ref], Float32Array);
      row._a = {
        mean: half(row.mean, row.meanScale, false), var: half(row.logVar, 1, true), mask: decode(row.mask, Uint8Array),
        ref: row.ref !== undefined ? d._refs[row.ref] : null, err: row.err ? half(row.err, 1, false) : null,
        sig: row.sig ? decode(row.sig, Int8Array) : null, flip: row.flip ? half(row.flip, 1, false) : null };
    }
    return row._a;
  }
  // scale by 2^exposure, clip, sRGB (reports.metrics.srgb_encode)
  function srgb(x) { x = x < 0 ? 0 : x > 1 ? 1 : x; return x <= 0.0031308 ? 12.92 * x : 1.055 * Math.pow(x, 1 / 2.4) - 0.055; }
  function lut(name, t, out, o) {  // matplotlib's lookup: entry floor(t * N), clipped to [0, N - 1]
    const m = B.colourMaps[name], n = m.length / 3, i = 3 * Math.max(0, Math.min(n - 1, Math.floor(t * n)));
    out[o] = m[i]; out[o + 1] = m[i + 1]; out[o + 2] = m[i + 2];
  }

  function draw(canvas, d, row, kind) {
    const W = d.w, H = d.h, a = arrays(d, d.rows[row]), ctx = canvas.getContext("2d");
    const img = ctx.createImageData(W, H), px = img.data, k = Math.pow(2, B.exposure);
    const [lo, hi] = d.varRange;
    for (let p = 0; p < W * H; p++) {
      const o = 4 * p, q = 3 * p;
      px[o + 3] = 255;
      if (!a.mask[p]) {  // not seen by the camera: a dark checkerboard
        const c = (((p % W) >> 2) + ((p / W | 0) >> 2)) & 1 ? 38 : 48; px[o] = px[o + 1] = px[o + 2] = c; continue;
      }
      if (!(isFinite(a.mean[q]) && isFinite(a.mean[q + 1]) && isFinite(a.mean[q + 2]))) {  // NaN/Inf: magenta
        px[o] = 255; px[o + 1] = 0; px[o + 2] = 255;
      } else if (kind === "mean") {
        for (let c = 0; c < 3; c++) px[o + c] = 255 * srgb(a.mean[q + c] * k);
      } else if (kind === "var") {
        const v = (a.var[q] + a.var[q + 1] + a.var[q + 2]) / 3;
        lut("viridis", v > 0 ? (Math.log10(v) - lo) / (hi - lo) : 0, px, o);
      } else if (kind === "err") {
        lut("rdbu", 0.5 + 0.5 * a.err[p] / d.errRange, px, o);
      } else if (kind === "flip") {  // HDR-FLIP in [0, 1] (reports/flip.py)
        lut("magma", a.flip[p], px, o);
      } else {  // significant bias over a dimmed grey copy of the mean
        const s = a.sig[p];
        if (s > 0) { px[o] = 230; px[o + 1] = 60; px[o + 2] = 50; }
        else if (s < 0) { px[o] = 60; px[o + 1] = 130; px[o + 2] = 235; }
        else { const g = 30 + 70 * srgb(k * (a.mean[q] + a.mean[q + 1] + a.mean[q + 2]) / 3); px[o] = px[o + 1] = px[o + 2] = g; }
      }
    }
    ctx.putImageData(img, 0, 0);
    canvas.dataset.ready = "1";
  }

  function Scene(el) {
    const id = +el.dataset.scene, d = B.scenes[id], view = { s: 1, x: 0, y: 0 };
    const panels = Array.from(el.querySelectorAll(".panel[data-kind]")), big = el.querySelector(".panel.big");
    const S = { el, d, view, flip: { row: 0, col: 0 } };
    const rows = d.rows.map((r, i) => i).filter((i) => !d.rows[i].error);
    S.apply = function () {
      const t = `translate(${view.x * 100}%, ${view.y * 100}%) scale(${view.s})`;
      panels.forEach((p) => { p.firstElementChild.style.transform = t; });
    };
    S.redraw = function (onlyExposure) {
      panels.forEach((p) => {
        const kind = p.dataset.kind;
        if (!onlyExposure || kind === "mean" || kind === "sig") draw(p.querySelector("canvas"), d, +p.dataset.row, kind);
      });
    };
    S.setFlip = function (row, col) {
      if (!rows.length) return;
      row = Math.max(0, Math.min(d.rows.length - 1, row));
      if (d.rows[row].error) return;
      col = (col + COLS.length) % COLS.length;
      if (col >= 2 && !d.rows[row].err) col = col === 2 ? 1 : 0;
      S.flip = { row, col };
      big.dataset.row = row; big.dataset.col = col; big.dataset.kind = COLS[col];
      draw(big.querySelector("canvas"), d, row, COLS[col]);
      el.querySelector(".flip-title").textContent = `${row + 1}: ${d.rows[row].label} — ${COL_NAMES[col]}`;
      el.querySelectorAll(".rowlabel").forEach((l) => l.classList.toggle("flipped", +l.dataset.row === row));
    };
    function clampView() {
      view.s = Math.max(1, Math.min(64, view.s));
      view.x = Math.max(1 - view.s, Math.min(0, view.x));
      view.y = Math.max(1 - view.s, Math.min(0, view.y));
    }
    function where(p, e) {
      const r = p.getBoundingClientRect();
      return { fx: (e.clientX - r.left) / r.width, fy: (e.clientY - r.top) / r.height, r };
    }
    function hover(fx, fy) {
      const u = (fx - view.x) / view.s, v = (fy - view.y) / view.s;
      const i = Math.floor(u * d.w), j = Math.floor(v * d.h);
      if (i < 0 || j < 0 || i >= d.w || j >= d.h) return;
      panels.forEach((p) => {
        const m = p.querySelector(".marker");
        m.style.cssText = `display:block;left:${(100 * i) / d.w}%;top:${(100 * j) / d.h}%;width:${100 / d.w}%;height:${100 / d.h}%`;
      });
      pixelTable(S, i, j);
    }
    let drag = null;
    panels.forEach((p) => {
      p.addEventListener("wheel", (e) => {
        e.preventDefault();
        const { fx, fy } = where(p, e), u = (fx - view.x) / view.s, v = (fy - view.y) / view.s;
        view.s *= Math.exp(-e.deltaY * 0.002);
        clampView();
        view.x = fx - u * view.s; view.y = fy - v * view.s;
        clampView(); S.apply(); hover(fx, fy);
      }, { passive: false });
      p.addEventListener("pointerdown", (e) => { drag = { p, x: e.clientX, y: e.clientY, moved: false }; p.setPointerCapture(e.pointerId); });
      p.addEventListener("pointermove", (e) => {
        B.active = S;
        const { fx, fy, r } = where(p, e);
        if (drag && drag.p === p) {
          view.x += (e.clientX - drag.x) / r.width; view.y += (e.clientY - drag.y) / r.height;
          drag.moved = drag.moved || Math.abs(e.clientX - drag.x) + Math.abs(e.clientY - drag.y) > 0;
          drag.x = e.clientX; drag.y = e.clientY; clampView(); S.apply();
        }
        hover(fx, fy);
      });
      p.addEventListener("pointerup", () => {
        if (drag && !drag.moved && p !== big) S.setFlip(+p.dataset.row, +p.dataset.col);
        drag = null;
      });
      p.addEventListener("dblclick", () => { view.s = 1; view.x = view.y = 0; S.apply(); });
    });
    el.addEventListener("mouseenter", () => { B.active = S; });
    el.addEventListener("mouseleave", () => { if (B.active === S) B.active = null; });
    S.rows = rows;
    S.redraw(false);
    if (rows.length) S.setFlip(rows[0], 0);
    return S;
  }

  function cellsText(a, q, n) { return Array.from(a.slice(q, q + n), (x) => x.toPrecision(4)).join("  "); }
  function pixelTable(S, i, j) {
    const d = S.d, p = j * d.w + i, q = 3 * p, t = S.el.querySelector(".pixel-values");
    S.el.querySelector(".pixel-title").textContent = `pixel (${i}, ${j}) — row ${j} from the top, column ${i}`;
    t.textContent = "";
    const head = t.insertRow();
    ["", "mean R G B", "std. error", "reference", "rel. error", "bias"].forEach((h) => { head.insertCell().textContent = h; });
    d.rows.forEach((r, k) => {
      if (r.error) return;
      const a = arrays(d, r), tr = t.insertRow();
      if (k === S.flip.row) tr.className = "flipped";
      tr.insertCell().textContent = `${k + 1} ${r.label}`;
      if (!a.mask[p]) { tr.insertCell().textContent = "not on the object"; return; }
      tr.insertCell().textContent = cellsText(a.mean, q, 3);
      tr.insertCell().textContent = Array.from(a.var.slice(q, q + 3), (x) => Math.sqrt(x).toPrecision(3)).join("  ");
      tr.insertCell().textContent = a.ref ? cellsText(a.ref, q, 3) : "—";
      tr.insertCell().textContent = a.err ? a.err[p].toPrecision(3) : "—";
      const s = a.sig ? a.sig[p] : 0, c = tr.insertCell();
      c.textContent = !a.sig ? "—" : s > 0 ? "too bright" : s < 0 ? "too dark" : "ok";
      if (s) c.className = "bad";
    });
  }

  function start() {
    const scenes = Array.from(document.querySelectorAll("section.scene")).map(Scene);
    const slider = document.getElementById("exposure"), label = document.getElementById("exposure-value");
    function setExposure(x) {
      B.exposure = Math.round(x * 10) / 10; slider.value = B.exposure; label.textContent = B.exposure.toFixed(1);
      scenes.forEach((S) => { S.redraw(true); S.setFlip(S.flip.row, S.flip.col); });
    }
    if (slider) slider.addEventListener("input", () => setExposure(+slider.value));
    document.addEventListener("keydown", (e) => {
      if (e.target.tagName === "INPUT" || e.ctrlKey || e.metaKey || e.altKey) return;
      if (e.key === "e" || e.key === "E") { setExposure(B.exposure + (e.key === "e" ? 0.5 : -0.5)); return; }
      const S = B.active;  // grid keys act on the grid under the mouse; elsewhere the page scrolls as usual
      if (!S) return;
      const f = S.flip, n = S.d.rows.length;
      let row = f.row, col = f.col;
      if (/^[1-9]$/.test(e.key)) row = +e.key - 1;
      else if (e.key === "ArrowDown" || e.key === "ArrowUp") {
        const dir = e.key === "ArrowDown" ? 1 : -1;
        do { row = (row + dir + n) % n; } while (S.d.rows[row].error && row !== f.row);
      } else if (e.key === "ArrowRight") col += 1;
      else if (e.key === "ArrowLeft") col -= 1;
      else if (e.key === "r") { S.view.s = 1; S.view.x = S.view.y = 0; S.apply(); return; }
      else return;
      e.preventDefault();
      if (row < n) S.setFlip(row, col);
    });
    B.ready = true;
  }
  if (document.readyState === "loading") document.addEventListener("DOMContentLoaded", start); else start();
})();
