/* Small interactive SVG line plots: axes with ticks, legend, hover readout, drag-to-zoom
 * (double-click resets), a movable cursor (playback time), optional equal aspect, hover
 * linked across plots (opts.onHover), min/max decimation to the pixel columns (20,000
 * samples draw as about 2 points per column, peaks kept), export as SVG or PNG.
 * Only drawing here: every number plotted comes from the server's API.
 */
"use strict";

const SVG_NS = "http://www.w3.org/2000/svg";

function svgEl(tag, attrs, parent) {
  const el = document.createElementNS(SVG_NS, tag);
  for (const [k, v] of Object.entries(attrs || {})) el.setAttribute(k, v);
  if (parent) parent.appendChild(el);
  return el;
}

/* Tick positions for the range [lo, hi]: about n "nice" steps (1, 2, 5 x 10^k). */
function niceTicks(lo, hi, n) {
  if (!(hi > lo)) { return [lo]; }
  const raw = (hi - lo) / n;
  const mag = Math.pow(10, Math.floor(Math.log10(raw)));
  const step = [1, 2, 2.5, 5, 10].map((m) => m * mag).find((s) => s >= raw) || 10 * mag;
  const ticks = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + 1e-9 * step; v += step) {
    ticks.push(Math.abs(v) < 1e-12 * step ? 0 : v);
  }
  return ticks;
}

function fmtTick(v) {
  const a = Math.abs(v);
  if (a === 0) return "0";
  if (a >= 1e4 || a < 1e-3) return v.toExponential(1);
  return String(parseFloat(v.toPrecision(4)));
}

class LinePlot {
  /* opts: {title, xlabel, ylabel, equal, sortedX (default true), height} */
  constructor(container, opts) {
    this.opts = Object.assign({ sortedX: true, equal: false, height: 300 }, opts || {});
    this.container = container;
    container.classList.add("plot");
    container.innerHTML = "";
    const title = document.createElement("div");
    title.className = "plot-title";
    title.textContent = this.opts.title || "";
    container.appendChild(title);
    this._exportButtons(title);
    this.width = 560;
    this.height = this.opts.height;
    this.margin = { l: 54, r: 10, t: 8, b: 36 };
    this.svg = svgEl("svg", { viewBox: `0 0 ${this.width} ${this.height}`, class: "plot-svg" },
      container);
    this.legend = document.createElement("div");
    this.legend.className = "plot-legend";
    container.appendChild(this.legend);
    this.readout = document.createElement("div");
    this.readout.className = "plot-readout";
    this.readout.textContent = "hover for values; drag to zoom, double-click to reset";
    container.appendChild(this.readout);
    this.series = [];
    this.hlines = [];
    this.view = null; // zoomed range, or null for the full data
    this.cursorIndex = null;
    this._bindEvents();
  }

  setData(series, hlines) {
    this.series = series.filter((s) => s && s.x && s.y && s.x.length);
    this.hlines = hlines || [];
    this.view = null;
    this._full = this._dataRange();
    this.render();
  }

  _dataRange() {
    let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
    for (const s of this.series) {
      for (let i = 0; i < s.x.length; i++) {
        const x = s.x[i], y = s.y[i];
        if (x === null || y === null) continue;
        if (x < x0) x0 = x; if (x > x1) x1 = x;
        if (y < y0) y0 = y; if (y > y1) y1 = y;
      }
    }
    for (const h of this.hlines) { if (h.y < y0) y0 = h.y; if (h.y > y1) y1 = h.y; }
    if (!isFinite(x0)) { x0 = 0; x1 = 1; y0 = 0; y1 = 1; }
    if (x1 - x0 < 1e-12) { x0 -= 0.5; x1 += 0.5; }
    if (y1 - y0 < 1e-9 * Math.max(1, Math.abs(y0))) { const c = y0; y0 = c - 1e-3 - 0.05 * Math.abs(c); y1 = c + 1e-3 + 0.05 * Math.abs(c); }
    const py = 0.05 * (y1 - y0);
    const px = this.opts.sortedX ? 0 : 0.05 * (x1 - x0);
    return { x0: x0 - px, x1: x1 + px, y0: y0 - py, y1: y1 + py };
  }

  _range() {
    const r = Object.assign({}, this.view || this._full);
    if (this.opts.equal) { // same metres per pixel on both axes
      const pw = this.width - this.margin.l - this.margin.r;
      const ph = this.height - this.margin.t - this.margin.b;
      const sx = (r.x1 - r.x0) / pw, sy = (r.y1 - r.y0) / ph;
      if (sx > sy) { const c = 0.5 * (r.y0 + r.y1), h = 0.5 * sx * ph; r.y0 = c - h; r.y1 = c + h; }
      else { const c = 0.5 * (r.x0 + r.x1), w = 0.5 * sy * pw; r.x0 = c - w; r.x1 = c + w; }
    }
    return r;
  }

  _scales() {
    const r = this._range();
    const m = this.margin;
    const pw = this.width - m.l - m.r, ph = this.height - m.t - m.b;
    return {
      r,
      sx: (x) => m.l + (x - r.x0) / (r.x1 - r.x0) * pw,
      sy: (y) => m.t + (1 - (y - r.y0) / (r.y1 - r.y0)) * ph,
      ix: (px) => r.x0 + (px - m.l) / pw * (r.x1 - r.x0),
      iy: (py) => r.y0 + (1 - (py - m.t) / ph) * (r.y1 - r.y0),
      pw, ph,
    };
  }

  render() {
    const svg = this.svg;
    while (svg.firstChild) svg.removeChild(svg.firstChild);
    const s = this._scales();
    this._s = s;
    const m = this.margin;
    const clipId = "clip" + Math.random().toString(36).slice(2);
    const defs = svgEl("defs", {}, svg);
    const cp = svgEl("clipPath", { id: clipId }, defs);
    svgEl("rect", { x: m.l, y: m.t, width: s.pw, height: s.ph }, cp);
    svgEl("rect", { x: m.l, y: m.t, width: s.pw, height: s.ph, class: "plot-bg" }, svg);
    const grid = svgEl("g", { class: "plot-grid" }, svg);
    const axes = svgEl("g", { class: "plot-axes" }, svg);
    for (const t of niceTicks(s.r.x0, s.r.x1, 6)) {
      const x = s.sx(t);
      svgEl("line", { x1: x, x2: x, y1: m.t, y2: m.t + s.ph }, grid);
      svgEl("text", { x, y: m.t + s.ph + 14, "text-anchor": "middle" }, axes).textContent = fmtTick(t);
    }
    for (const t of niceTicks(s.r.y0, s.r.y1, 5)) {
      const y = s.sy(t);
      svgEl("line", { x1: m.l, x2: m.l + s.pw, y1: y, y2: y }, grid);
      svgEl("text", { x: m.l - 5, y: y + 4, "text-anchor": "end" }, axes).textContent = fmtTick(t);
    }
    svgEl("text", { x: m.l + s.pw / 2, y: this.height - 4, "text-anchor": "middle", class: "plot-label" }, axes)
      .textContent = this.opts.xlabel || "";
    svgEl("text", { x: 12, y: m.t + s.ph / 2, "text-anchor": "middle", class: "plot-label",
      transform: `rotate(-90 12 ${m.t + s.ph / 2})` }, axes).textContent = this.opts.ylabel || "";
    const data = svgEl("g", { "clip-path": `url(#${clipId})` }, svg);
    for (const h of this.hlines) {
      svgEl("line", { x1: m.l, x2: m.l + s.pw, y1: s.sy(h.y), y2: s.sy(h.y), stroke: h.color || "#c00",
        "stroke-dasharray": "4 3", "stroke-width": 1 }, data);
    }
    for (const ser of this.series) {
      const pts = !this.opts.sortedX ? thinPixels(ser, s)
        : this.opts.decimate === false ? everyPoint(ser, s) : decimateColumns(ser, s);
      svgEl("polyline", { points: pts.join(" "), fill: "none", stroke: ser.color || "#333",
        "stroke-width": ser.width || 1.6, "stroke-dasharray": ser.dash || "none",
        class: "plot-line" }, data);
      if (ser.markers) {
        for (const mk of ser.markers) {
          svgEl("circle", { cx: s.sx(ser.x[mk.i]), cy: s.sy(ser.y[mk.i]), r: mk.r || 3.5, fill: mk.fill || mk.color,
            stroke: mk.color, "stroke-width": 1.5, class: mk.cls || "" }, data);
        }
      }
    }
    this.cursorGroup = svgEl("g", { class: "plot-cursor" }, data);
    this.hoverGroup = svgEl("g", { class: "plot-hover" }, data);
    this.zoomRect = svgEl("rect", { class: "plot-zoom", visibility: "hidden" }, svg);
    this.overlay = svgEl("rect", { x: m.l, y: m.t, width: s.pw, height: s.ph, class: "plot-overlay" }, svg);
    this.legend.innerHTML = "";
    for (const ser of this.series) {
      if (!ser.label) continue;
      const item = document.createElement("span");
      item.className = "plot-legend-item";
      const sw = document.createElement("span");
      sw.className = "swatch" + (ser.dash ? " dashed" : "");
      sw.style.borderColor = ser.color || "#333";
      item.appendChild(sw);
      item.appendChild(document.createTextNode(ser.label));
      this.legend.appendChild(item);
    }
    for (const h of this.hlines) {
      if (!h.label) continue;
      const item = document.createElement("span");
      item.className = "plot-legend-item";
      item.innerHTML = `<span class="swatch dashed" style="border-color:${h.color || "#c00"}"></span>`;
      item.appendChild(document.createTextNode(h.label));
      this.legend.appendChild(item);
    }
    this._drawCursor();
  }

  /* Mark sample i of every series (the playback frame). */
  setCursor(i) {
    this.cursorIndex = i;
    this._drawCursor();
  }

  _drawCursor() {
    if (!this.cursorGroup) return;
    const g = this.cursorGroup, s = this._s;
    while (g.firstChild) g.removeChild(g.firstChild);
    const i = this.cursorIndex;
    if (i === null || !this.series.length) return;
    const first = this.series[0];
    if (i >= first.x.length) return;
    if (this.opts.sortedX) {
      const x = s.sx(first.x[i]);
      svgEl("line", { x1: x, x2: x, y1: this.margin.t, y2: this.margin.t + s.ph, class: "cursor-line" }, g);
    }
    for (const ser of this.series) {
      if (ser.noCursor || i >= ser.x.length || ser.y[i] === null) continue;
      svgEl("circle", { cx: s.sx(ser.x[i]), cy: s.sy(ser.y[i]), r: 3.5, fill: ser.color || "#333",
        stroke: "#fff", "stroke-width": 1 }, g);
    }
  }

  _nearest(px, py) {
    const s = this._s;
    const ref = this.series[0];
    if (!ref) return null;
    if (this.opts.sortedX) return nearestIndex(ref.x, s.ix(px));
    let best = null, bd = Infinity;
    for (let i = 0; i < ref.x.length; i++) {
      const dx = s.sx(ref.x[i]) - px, dy = s.sy(ref.y[i]) - py, d = dx * dx + dy * dy;
      if (d < bd) { bd = d; best = i; }
    }
    return best;
  }

  _pointer(ev) {
    const rect = this.svg.getBoundingClientRect();
    return [(ev.clientX - rect.left) / rect.width * this.width,
      (ev.clientY - rect.top) / rect.height * this.height];
  }

  _bindEvents() {
    let drag = null;
    this.svg.addEventListener("mousedown", (ev) => {
      if (!this._s) return;
      drag = this._pointer(ev);
      ev.preventDefault();
    });
    this.svg.addEventListener("mousemove", (ev) => {
      if (!this._s) return;
      const [px, py] = this._pointer(ev);
      if (drag) {
        const x = Math.min(drag[0], px), y = Math.min(drag[1], py);
        Object.entries({ x, y, width: Math.abs(px - drag[0]), height: Math.abs(py - drag[1]), visibility: "visible" })
          .forEach(([k, v]) => this.zoomRect.setAttribute(k, v));
      }
      this._hover(px, py);
    });
    const finish = (ev) => {
      if (!drag) return;
      const [px, py] = this._pointer(ev);
      const s = this._s;
      this.zoomRect.setAttribute("visibility", "hidden");
      if (Math.abs(px - drag[0]) > 6 && Math.abs(py - drag[1]) > 6) {
        const xa = s.ix(drag[0]), xb = s.ix(px), ya = s.iy(drag[1]), yb = s.iy(py);
        this.view = { x0: Math.min(xa, xb), x1: Math.max(xa, xb), y0: Math.min(ya, yb), y1: Math.max(ya, yb) };
        this.render();
      }
      drag = null;
    };
    this.svg.addEventListener("mouseup", finish);
    this.svg.addEventListener("mouseleave", (ev) => {
      finish(ev);
      if (this.hoverGroup) while (this.hoverGroup.firstChild) this.hoverGroup.removeChild(this.hoverGroup.firstChild);
    });
    this.svg.addEventListener("dblclick", () => { this.view = null; this.render(); });
  }

  _hover(px, py) {
    const i = this._nearest(px, py);
    const g = this.hoverGroup;
    if (i === null || !g) return;
    while (g.firstChild) g.removeChild(g.firstChild);
    const s = this._s;
    const parts = [];
    const fmt = this.opts.format || ((v) => (v === null ? "-" : v.toPrecision(5)));
    if (this.opts.sortedX) {
      const x = s.sx(this.series[0].x[i]);
      svgEl("line", { x1: x, x2: x, y1: this.margin.t, y2: this.margin.t + s.ph, class: "hover-line" }, g);
      parts.push(`${this.opts.xname || "x"} = ${fmt(this.series[0].x[i])}`);
    } else if (this.opts.tOf) {
      parts.push(`t = ${this.opts.tOf(i).toFixed(3)} s`);
      parts.push(`${this.opts.xname || "x"} = ${fmt(this.series[0].x[i])}`);
    }
    const x0 = this.series[0].x[i];
    for (const ser of this.series) {
      const k = this.opts.sortedX ? nearestIndex(ser.x, x0) : i; // overlaid runs: their own sample at that time
      if (ser.noHover || k >= ser.y.length || ser.y[k] === null) continue;
      svgEl("circle", { cx: s.sx(ser.x[k]), cy: s.sy(ser.y[k]), r: 3, fill: "none", stroke: ser.color, "stroke-width": 1.5 }, g);
      parts.push(`${ser.label || "y"}: ${fmt(ser.y[k])}`);
    }
    this.readout.textContent = parts.join("   ");
    if (this.opts.onHover && this.opts.sortedX && !this._linked) this.opts.onHover(this.series[0].x[i], this);
  }

  /* Show the hover line at x (a time) because another plot is hovered there. */
  hoverAt(x) {
    if (!this._s || !this.opts.sortedX || !this.series.length) return;
    this._linked = true;
    this._hover(this._s.sx(Math.min(Math.max(x, this._s.r.x0), this._s.r.x1)), 0);
    this._linked = false;
  }

  _exportButtons(title) {
    const box = document.createElement("span");
    box.className = "plot-export";
    for (const fmt of ["svg", "png"]) {
      const b = document.createElement("button");
      b.type = "button";
      b.textContent = fmt.toUpperCase();
      b.title = `download this plot as ${fmt.toUpperCase()}`;
      b.className = `export-${fmt}`;
      b.addEventListener("click", () => this.download(fmt));
      box.appendChild(b);
    }
    title.appendChild(box);
  }

  /* The plot as a standalone SVG document: styles inlined, title and legend drawn in. */
  svgText() {
    const legend = [...this.series.filter((s) => s.label), ...this.hlines.filter((h) => h.label)];
    const rows = Math.ceil(legend.length / 3), extraTop = 20, extraBottom = 16 * rows + 6;
    const out = this.svg.cloneNode(true);
    inlineStyles(this.svg, out);
    out.querySelectorAll(".plot-overlay, .plot-zoom, .plot-hover").forEach((el) => el.remove());
    out.setAttribute("xmlns", SVG_NS);
    const h = this.height + extraTop + extraBottom;
    out.setAttribute("viewBox", `0 ${-extraTop} ${this.width} ${h}`);
    out.setAttribute("width", this.width * 2);
    out.setAttribute("height", h * 2);
    out.removeAttribute("class");
    out.insertBefore(svgEl("rect", { x: 0, y: -extraTop, width: this.width, height: h, fill: "#fff" }), out.firstChild);
    const font = "font-family:DejaVu Sans,sans-serif;";
    svgEl("text", { x: this.margin.l, y: -6, style: font + "font-size:13px;font-weight:600;fill:#1d2430" }, out)
      .textContent = this.opts.title || "";
    legend.forEach((ser, k) => {
      const x = this.margin.l + (k % 3) * 165, y = this.height + 12 + 16 * Math.floor(k / 3);
      svgEl("line", { x1: x, x2: x + 18, y1: y - 4, y2: y - 4, stroke: ser.color || "#c00", "stroke-width": 2.5,
        "stroke-dasharray": ser.dash || (ser.x ? "none" : "4 3") }, out);
      svgEl("text", { x: x + 24, y, style: font + "font-size:11px;fill:#333" }, out).textContent = ser.label;
    });
    return new XMLSerializer().serializeToString(out);
  }

  async download(fmt) {
    const name = (this.opts.title || "plot").replace(/[^A-Za-z0-9]+/g, "_").replace(/^_|_$/g, "");
    const svgBlob = new Blob([this.svgText()], { type: "image/svg+xml" });
    if (fmt === "svg") return saveBlob(svgBlob, `${name}.svg`);
    const url = URL.createObjectURL(svgBlob);
    try {
      const img = new Image();
      await new Promise((ok, fail) => { img.onload = ok; img.onerror = () => fail(new Error("the plot could not be drawn")); img.src = url; });
      const canvas = document.createElement("canvas");
      canvas.width = img.naturalWidth; canvas.height = img.naturalHeight;
      canvas.getContext("2d").drawImage(img, 0, 0);
      const png = await new Promise((ok) => canvas.toBlob(ok, "image/png"));
      saveBlob(png, `${name}.png`);
    } finally { URL.revokeObjectURL(url); }
  }
}

/* The index of the sample of the sorted array xs nearest to x (binary search). */
function nearestIndex(xs, x) {
  let lo = 0, hi = xs.length - 1;
  while (hi - lo > 1) { const mid = (lo + hi) >> 1; if (xs[mid] < x) lo = mid; else hi = mid; }
  return Math.abs(xs[lo] - x) <= Math.abs(xs[hi] - x) ? lo : hi;
}

/* Points of a series sorted in x: at most the first, min, max and last y of each pixel column
 * (2 to 4 points per column), so a 20,000-sample series keeps its peaks at a few hundred points. */
function decimateColumns(ser, s) {
  const pts = [];
  const n = ser.x.length;
  if (n <= 4 * s.pw) return everyPoint(ser, s); // few enough: every sample
  let col = null, first, last, lo, hi;
  const flush = () => {
    if (col === null) return;
    const seen = new Set();
    for (const i of [first, lo, hi, last].sort((a, b) => a - b)) {
      if (seen.has(i)) continue;
      seen.add(i);
      pts.push(s.sx(ser.x[i]).toFixed(2) + "," + s.sy(ser.y[i]).toFixed(2));
    }
  };
  for (let i = 0; i < n; i++) {
    if (ser.x[i] === null || ser.y[i] === null) continue;
    const c = Math.floor(s.sx(ser.x[i]));
    if (c !== col) { flush(); col = c; first = lo = hi = i; }
    if (ser.y[i] < ser.y[lo]) lo = i;
    if (ser.y[i] > ser.y[hi]) hi = i;
    last = i;
  }
  flush();
  return pts;
}

/* Every sample as a point (no decimation; the benchmark's peer). */
function everyPoint(ser, s) {
  const pts = [];
  for (let i = 0; i < ser.x.length; i++) {
    if (ser.x[i] !== null && ser.y[i] !== null) pts.push(s.sx(ser.x[i]).toFixed(2) + "," + s.sy(ser.y[i]).toFixed(2));
  }
  return pts;
}

/* Points of a curve in the plane (not sorted in x): those 0.5 px or more from the last kept. */
function thinPixels(ser, s) {
  const pts = [];
  let px = null, py = null;
  for (let i = 0; i < ser.x.length; i++) {
    if (ser.x[i] === null || ser.y[i] === null) continue;
    const x = s.sx(ser.x[i]), y = s.sy(ser.y[i]);
    if (px !== null && Math.abs(x - px) < 0.5 && Math.abs(y - py) < 0.5 && i !== ser.x.length - 1) continue;
    pts.push(x.toFixed(2) + "," + y.toFixed(2));
    px = x; py = y;
  }
  return pts;
}

const INLINE_PROPS = ["fill", "fill-opacity", "stroke", "stroke-width", "stroke-dasharray", "stroke-opacity",
  "font-size", "font-family", "font-weight", "visibility", "opacity"];

/* Copy the computed style of each element of `from` onto its twin in `to` (CSS classes do not
 * travel with an exported SVG). */
function inlineStyles(from, to) {
  const a = [from, ...from.querySelectorAll("*")], b = [to, ...to.querySelectorAll("*")];
  a.forEach((el, k) => {
    const cs = getComputedStyle(el);
    b[k].setAttribute("style", INLINE_PROPS.map((p) => `${p}:${cs.getPropertyValue(p)}`).join(";"));
  });
}

function saveBlob(blob, name) {
  const a = document.createElement("a");
  a.href = URL.createObjectURL(blob);
  a.download = name;
  document.body.appendChild(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 1000);
}

window.LinePlot = LinePlot;
window.saveBlob = saveBlob;
window.svgEl = svgEl;
window.niceTicks = niceTicks;
window.fmtTick = fmtTick;
