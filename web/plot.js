// A small canvas plotter: stacked panels sharing the time axis, each with its legend above
// the data (never over it), ±2σ bands drawn as edge lines over a faint fill (overlapping
// bands stay readable), dashes so that no curve depends on colour alone, and arrows at the
// panel's edge where a curve leaves a fixed range. Bands are filled only where there are at
// most two of them.

const PAD = { left: 78, right: 24, bottom: 40 };
const TITLE = 22;
const LEGEND_ROW = 17;
const FONT = '12px system-ui, sans-serif';

export function niceTicks(lo, hi, count = 6) {
  const span = hi - lo || 1;
  const raw = span / count;
  const mag = 10 ** Math.floor(Math.log10(raw));
  const step = [1, 2, 2.5, 5, 10].map((f) => f * mag).find((s) => span / s <= count) || 10 * mag;
  const ticks = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) ticks.push(Math.abs(v) < step * 1e-9 ? 0 : v);
  return ticks;
}

export function fmt(v) {
  const a = Math.abs(v);
  if (a !== 0 && (a >= 1e5 || a < 1e-3)) return v.toExponential(1);
  return String(Number(v.toPrecision(6)));
}

/** The range of every finite value of `arrays`, padded by 6 % ([-1, 1] when there is none). */
export function extent(arrays) {
  let lo = Infinity, hi = -Infinity;
  for (const a of arrays) for (const v of a) if (Number.isFinite(v)) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
  if (!Number.isFinite(lo)) return [-1, 1];
  const pad = (hi - lo) * 0.06 || Math.max(Math.abs(hi), 1) * 0.1;
  return [lo - pad, hi + pad];
}

/** Legend entries laid out in rows that fit `width`: [{s, x, row}], and the row count. */
function legendLayout(ctx, series, width) {
  ctx.font = FONT;
  const items = [];
  let x = 0, row = 0;
  for (const s of series.filter((s) => s.label)) {
    const w = 34 + ctx.measureText(s.label).width + 16;
    if (x > 0 && x + w > width) { x = 0; row += 1; }
    items.push({ s, x, row });
    x += w;
  }
  return { items, rows: items.length ? row + 1 : 0 };
}

/** The title's lines at this width (words wrapped); kept for the next draw of the same title. */
const wrapped = new Map();
function titleLines(ctx, title, width) {
  const key = `${width}|${title}`;
  if (wrapped.has(key)) return wrapped.get(key);
  ctx.font = '13px system-ui, sans-serif';
  if (wrapped.size > 64) wrapped.clear();
  const lines = [''];
  for (const word of title.split(' ')) {
    const next = lines[lines.length - 1] ? `${lines[lines.length - 1]} ${word}` : word;
    if (ctx.measureText(next).width > width && lines[lines.length - 1]) lines.push(word);
    else lines[lines.length - 1] = next;
  }
  wrapped.set(key, lines);
  return lines;
}

/** The pixels of the panel's header (title and legend rows) at this width. */
function headerHeight(ctx, spec, width) {
  return TITLE * titleLines(ctx, spec.title, width - 16).length + legendLayout(ctx, spec.series, width - PAD.left - PAD.right).rows * LEGEND_ROW + 6;
}

/** The polyline through the finite points of (xs, ys) onto `path` (a context or a Path2D). */
function trace(path, xs, ys) {
  let pen = false;
  for (let i = 0; i < ys.length; i++) {
    if (!Number.isFinite(ys[i])) { pen = false; continue; }
    const Y = Math.max(-1e6, Math.min(1e6, ys[i]));
    if (pen) path.lineTo(xs[i], Y); else { path.moveTo(xs[i], Y); pen = true; }
  }
}

/**
 * Stroke the polyline through (xs, ys). Chromium's software raster (no GPU: many desktops,
 * every CI) strokes a line wider than one device pixel as a polygon with a join at each of
 * its thousand vertices, ~8× the time of a one-pixel "hairline" (web/bench/canvas.mjs);
 * the page's curves (1.8–2 px) took most of a slider step's main-thread time that way. On a
 * canvas at one device pixel per CSS pixel, a curve up to two pixels wide is therefore three
 * hairlines offset by its width less one pixel, right and down: the same ink, horizontally,
 * vertically and diagonally, at three hairlines' cost. Elsewhere (SVG, high-density
 * screens, which composite on the GPU) the line is stroked as it is.
 */
function strokeLine(ctx, xs, ys) {
  const scale = typeof ctx.getTransform === 'function' ? ctx.getTransform().a : 0;
  const spread = ctx.lineWidth - 1;
  if (!(scale === 1 && spread > 0.05 && spread <= 1 && typeof Path2D === 'function')) {
    ctx.beginPath(); trace(ctx, xs, ys); ctx.stroke();
    return;
  }
  const path = new Path2D();
  trace(path, xs, ys);
  ctx.save();
  ctx.lineWidth = 1;
  const h = spread / 2;
  for (const [dx, dy] of [[-h, -h], [h, -h], [-h, h]]) {
    ctx.translate(dx, dy); ctx.stroke(path); ctx.translate(-dx, -dy);
  }
  ctx.restore();
}

/**
 * Fill the band between the pixel rows `up` and `lo` over the points [start, end), a vertex
 * every `every` points: each bucket's vertex takes the band's envelope over the bucket (the
 * highest `up`, the lowest `lo`), so the faint fill covers the band without a gap while its
 * edges, drawn point by point, keep every wiggle. A polygon's cost in Chromium's software
 * raster grows with its vertices (2,000 of them: 2.5 ms per band, web/bench/canvas.mjs).
 */
function fillBand(ctx, xs, up, lo, start, end, every) {
  const top = [], bottom = [];
  for (let b = start; b < end; b += every) {
    const e = Math.min(end, b + every);
    let u = Infinity, l = -Infinity;
    for (let k = b; k < e; k++) { u = Math.min(u, up[k]); l = Math.max(l, lo[k]); }
    // the first and last vertices at the run's ends, the others at their buckets' middles
    const x = b === start ? xs[start] : e === end ? xs[end - 1] : xs[(b + e - 1) >> 1];
    top.push([x, Math.max(-1e6, u)]); bottom.push([x, Math.min(1e6, l)]);
  }
  if (every > 1 && end - start > 1 && top[top.length - 1][0] !== xs[end - 1]) {
    top.push([xs[end - 1], Math.max(-1e6, up[end - 1])]); bottom.push([xs[end - 1], Math.min(1e6, lo[end - 1])]);
  }
  ctx.beginPath();
  for (const [x, y] of top) ctx.lineTo(x, y);
  for (let k = bottom.length - 1; k >= 0; k--) ctx.lineTo(bottom[k][0], bottom[k][1]);
  ctx.closePath(); ctx.fill();
}

/** Draw one panel in `box` (the data area); returns which series leave the y range. */
function panel(ctx, box, spec) {
  const { x, y, w, h } = box;
  const [x0, x1] = spec.xRange;
  const [y0, y1] = spec.yRange;
  const px = (t) => x + ((t - x0) / (x1 - x0)) * w;
  const py = (v) => y + h - ((v - y0) / (y1 - y0)) * h;
  ctx.save();
  ctx.font = '13px system-ui, sans-serif';
  ctx.fillStyle = '#222';
  ctx.textAlign = 'left';
  const lines = titleLines(ctx, spec.title, spec.width - 16);
  lines.forEach((line, k) => ctx.fillText(line, 8, y - spec.header + 15 + k * TITLE));
  const legendTop = y - spec.header + TITLE * lines.length;
  // legend rows, between the title and the data
  const legend = legendLayout(ctx, spec.series, w);
  ctx.font = FONT;
  for (const { s, x: lx, row } of legend.items) {
    const ly = legendTop + row * LEGEND_ROW + 8;
    const X = x + lx;
    if (s.band) { ctx.fillStyle = s.bandColor; ctx.fillRect(X, ly - 6, 28, 12); }
    ctx.strokeStyle = s.color; ctx.lineWidth = s.width ?? 2; ctx.setLineDash(s.dash ?? []);
    ctx.beginPath(); ctx.moveTo(X, ly); ctx.lineTo(X + 28, ly); ctx.stroke(); ctx.setLineDash([]);
    ctx.fillStyle = '#222'; ctx.fillText(s.label, X + 34, ly + 4);
  }
  // axes
  ctx.strokeStyle = '#e6e6e6';
  ctx.lineWidth = 1;
  ctx.fillStyle = '#444';
  const xt = niceTicks(x0, x1, Math.max(3, Math.floor(w / 70)));
  xt.forEach((t, i) => {
    ctx.beginPath(); ctx.moveTo(px(t), y); ctx.lineTo(px(t), y + h); ctx.stroke();
    // the last tick's label ends at the axis' end instead of being cut by the canvas edge
    ctx.textAlign = i === xt.length - 1 && px(t) > x + w - 20 ? 'right' : 'center';
    ctx.fillText(fmt(t), i === xt.length - 1 ? Math.min(px(t), x + w + PAD.right - 2) : px(t), y + h + 15);
  });
  for (const v of niceTicks(y0, y1, Math.max(3, Math.floor(h / 40)))) {
    ctx.beginPath(); ctx.moveTo(x, py(v)); ctx.lineTo(x + w, py(v)); ctx.stroke();
    ctx.textAlign = 'right'; ctx.fillText(fmt(v), x - 6, py(v) + 4);
  }
  ctx.strokeStyle = '#888';
  ctx.strokeRect(x, y, w, h);
  // marked times (t = h, where the delayed state starts to be the system's own)
  for (const m of spec.marks ?? []) {
    if (!(m.t > x0 && m.t < x1)) continue;
    ctx.strokeStyle = '#333'; ctx.lineWidth = 1.2; ctx.setLineDash([5, 4]);
    ctx.beginPath(); ctx.moveTo(px(m.t), y); ctx.lineTo(px(m.t), y + h); ctx.stroke(); ctx.setLineDash([]);
    ctx.fillStyle = '#222'; ctx.textAlign = px(m.t) > x + w - 120 ? 'right' : 'left';
    ctx.fillText(m.label, px(m.t) + (ctx.textAlign === 'right' ? -4 : 4), y + h - 6);
    ctx.fillStyle = '#444';
  }
  ctx.textAlign = 'center';
  ctx.fillText('t', x + w / 2, y + h + 32);
  ctx.save();
  ctx.translate(x - 60, y + h / 2); ctx.rotate(-Math.PI / 2);
  ctx.fillText(spec.yLabel, 0, 0);
  ctx.restore();

  // data, clipped to the box
  ctx.save();
  ctx.beginPath(); ctx.rect(x, y, w, h); ctx.clip();
  const tMax = spec.tMax ?? Infinity;
  const off = [];
  // with more than two bands a fill per band turns murky: then the bands are edges only
  const fill = spec.series.filter((s) => s.band).length <= 2;
  const columns = new Map();
  for (const s of spec.series) {
    let n = s.t.length;
    while (n > 0 && s.t[n - 1] > tMax) n--;
    // the series of a panel share their time axis: mapped to pixels once
    let xs = columns.get(s.t);
    if (!xs) { xs = Float64Array.from(s.t, px); columns.set(s.t, xs); }
    const at = (f) => { const out = new Float64Array(n); for (let i = 0; i < n; i++) out[i] = f(i); return out; };
    if (s.band) {
      const up = at((i) => py(s.y[i] + s.band[i]));
      const lo = at((i) => py(s.y[i] - s.band[i]));
      ctx.fillStyle = s.bandColor;
      let start = -1;
      for (let i = 0; i <= n && fill; i++) {
        const ok = i < n && Number.isFinite(up[i]) && Number.isFinite(lo[i]);
        if (ok && start < 0) start = i;
        if (!ok && start >= 0) {
          fillBand(ctx, xs, up, lo, start, i, Math.max(1, Math.ceil((n * 3) / w)));
          start = -1;
        }
      }
      ctx.strokeStyle = s.color; ctx.globalAlpha = fill ? 0.55 : 0.8; ctx.lineWidth = fill ? 0.8 : 1; ctx.setLineDash(s.dash ?? [3, 3]);
      strokeLine(ctx, xs, up); strokeLine(ctx, xs, lo);
      ctx.globalAlpha = 1;
    }
    ctx.strokeStyle = s.color;
    ctx.lineWidth = s.width ?? 1.8;
    ctx.setLineDash(s.dash ?? []);
    strokeLine(ctx, xs, at((i) => py(s.y[i])));
    ctx.setLineDash([]);
    // where a curve stops (its estimator diverged): a cross on its last finite point
    if (s.mark != null) {
      let i = n - 1;
      while (i >= 0 && !(s.t[i] <= s.mark && Number.isFinite(s.y[i]))) i--;
      if (i >= 0) {
        const [X, Y] = [xs[i], Math.max(y + 6, Math.min(y + h - 6, py(s.y[i])))];
        ctx.strokeStyle = s.color; ctx.lineWidth = 2.5;
        ctx.beginPath(); ctx.moveTo(X - 6, Y - 6); ctx.lineTo(X + 6, Y + 6); ctx.moveTo(X - 6, Y + 6); ctx.lineTo(X + 6, Y - 6); ctx.stroke();
      }
    }
    // where the curve leaves a fixed range: one arrow at the edge per excursion
    if (spec.fixed) {
      let side = 0;
      const excursions = [];
      for (let i = 0; i < n; i++) {
        const v = s.y[i];
        const now = !Number.isFinite(v) ? side : v > y1 ? 1 : v < y0 ? -1 : 0;
        if (now !== 0 && now !== side) excursions.push({ i, side: now });
        side = now;
      }
      ctx.fillStyle = s.color;
      let lastX = -Infinity;
      for (const e of excursions) {
        if (xs[e.i] - lastX < 14) continue;
        lastX = xs[e.i];
        const ax = Math.min(Math.max(xs[e.i], x + 7), x + w - 7);
        const ay = e.side > 0 ? y + 2 : y + h - 2;
        // apex on the edge the curve crossed, base inside the panel
        ctx.beginPath();
        ctx.moveTo(ax, ay); ctx.lineTo(ax - 7, ay + 12 * e.side); ctx.lineTo(ax + 7, ay + 12 * e.side); ctx.closePath();
        ctx.strokeStyle = '#fff'; ctx.lineWidth = 1.5; ctx.setLineDash([]);
        ctx.stroke(); ctx.fill();
      }
      if (excursions.length) off.push({ label: s.id ?? s.label, above: excursions.some((e) => e.side > 0), below: excursions.some((e) => e.side < 0), endsOff: side !== 0 });
    }
  }
  ctx.restore();
  ctx.restore();
  return off;
}

/**
 * Draw stacked panels [{title, yLabel, series, yRange?}] sharing the time axis, each
 * `panelHeight` CSS pixels of data plus its header. A panel with `yRange` is fixed to it
 * (arrows mark curves that leave it). Returns per panel {yRange, off: [{label, above,
 * below, endsOff}]}.
 */
export function drawPanels(canvas, panels, xRange, tMax, { panelHeight = 200, ctx: given, width, footer } = {}) {
  const cssW = width || canvas.clientWidth || canvas.width;
  const probe = given ?? canvas.getContext('2d');
  const headers = panels.map((p) => headerHeight(probe, p, cssW));
  const cssH = headers.reduce((a, hh) => a + hh + panelHeight + PAD.bottom, 0) + (footer ? 22 : 0);
  let ctx = given;
  if (!ctx) {
    const dpr = window.devicePixelRatio || 1;
    // resize only when the size changes (any assignment reallocates the bitmap)
    const [W, H] = [Math.round(cssW * dpr), Math.round(cssH * dpr)];
    if (canvas.style.height !== `${cssH}px`) canvas.style.height = `${cssH}px`;
    if (canvas.width !== W) canvas.width = W;
    if (canvas.height !== H) canvas.height = H;
    ctx = canvas.getContext('2d');
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  }
  ctx.fillStyle = '#fff';
  ctx.fillRect(0, 0, cssW, cssH);
  if (footer) {
    // what the figure is of (an exported figure carries its scenario)
    ctx.fillStyle = '#333'; ctx.font = FONT; ctx.textAlign = 'left';
    ctx.fillText(footer, 8, cssH - 7);
  }
  let top = 0;
  return panels.map((p, i) => {
    const header = headers[i];
    const box = { x: PAD.left, y: top + header, w: cssW - PAD.left - PAD.right, h: panelHeight };
    top += header + panelHeight + PAD.bottom;
    const yRange = p.yRange ?? extent(p.series.flatMap((s) => (s.band ? [s.y.map((v, k) => v + s.band[k]), s.y.map((v, k) => v - s.band[k])] : [s.y])));
    const off = panel(ctx, box, { ...p, xRange, yRange, tMax, header, width: cssW, fixed: Boolean(p.yRange) });
    return { yRange, off, size: [cssW, cssH], box };
  });
}

/**
 * A recording 2-D context with the subset of CanvasRenderingContext2D the plotter uses,
 * writing SVG: the "Download SVG" of the page draws the same panels through it.
 */
export class SvgContext {
  constructor(width, height) {
    this.w = width; this.h = height; this.out = []; this.path = ''; this.stack = [];
    this.st = { fillStyle: '#000', strokeStyle: '#000', lineWidth: 1, font: FONT, textAlign: 'start', globalAlpha: 1, dash: [], clip: null, transform: '' };
    this.clipId = 0;
    this.measure = new OffscreenCanvas(1, 1).getContext('2d');
  }
  set fillStyle(v) { this.st.fillStyle = v; } get fillStyle() { return this.st.fillStyle; }
  set strokeStyle(v) { this.st.strokeStyle = v; } get strokeStyle() { return this.st.strokeStyle; }
  set lineWidth(v) { this.st.lineWidth = v; } get lineWidth() { return this.st.lineWidth; }
  set font(v) { this.st.font = v; } get font() { return this.st.font; }
  set textAlign(v) { this.st.textAlign = v; } get textAlign() { return this.st.textAlign; }
  set globalAlpha(v) { this.st.globalAlpha = v; } get globalAlpha() { return this.st.globalAlpha; }
  setLineDash(d) { this.st.dash = d; }
  save() { this.stack.push({ ...this.st }); }
  restore() { this.st = this.stack.pop() ?? this.st; }
  translate(x, y) { this.st.transform += ` translate(${x} ${y})`; }
  rotate(a) { this.st.transform += ` rotate(${(a * 180) / Math.PI})`; }
  setTransform() {}
  measureText(t) { this.measure.font = this.st.font; return this.measure.measureText(t); }
  beginPath() { this.path = ''; }
  moveTo(x, y) { this.path += `M${x.toFixed(2)} ${y.toFixed(2)}`; }
  lineTo(x, y) { this.path += (this.path ? 'L' : 'M') + `${x.toFixed(2)} ${y.toFixed(2)}`; }
  closePath() { this.path += 'Z'; }
  rect(x, y, w, h) { this.path += `M${x} ${y}h${w}v${h}h${-w}Z`; }
  attrs() {
    const a = [];
    if (this.st.clip) a.push(`clip-path="url(#c${this.st.clip})"`);
    if (this.st.transform) a.push(`transform="${this.st.transform.trim()}"`);
    if (this.st.globalAlpha !== 1) a.push(`opacity="${this.st.globalAlpha}"`);
    return a.join(' ');
  }
  stroke() {
    if (!this.path) return;
    const dash = this.st.dash.length ? ` stroke-dasharray="${this.st.dash.join(' ')}"` : '';
    this.out.push(`<path d="${this.path}" fill="none" stroke="${this.st.strokeStyle}" stroke-width="${this.st.lineWidth}"${dash} ${this.attrs()}/>`);
  }
  fill() { if (this.path) this.out.push(`<path d="${this.path}" fill="${this.st.fillStyle}" ${this.attrs()}/>`); }
  fillRect(x, y, w, h) { this.out.push(`<rect x="${x}" y="${y}" width="${w}" height="${h}" fill="${this.st.fillStyle}" ${this.attrs()}/>`); }
  strokeRect(x, y, w, h) { this.out.push(`<rect x="${x}" y="${y}" width="${w}" height="${h}" fill="none" stroke="${this.st.strokeStyle}" stroke-width="${this.st.lineWidth}" ${this.attrs()}/>`); }
  clip() { this.clipId += 1; this.out.push(`<clipPath id="c${this.clipId}"><path d="${this.path}"/></clipPath>`); this.st.clip = this.clipId; }
  fillText(text, x, y) {
    const anchor = { center: 'middle', right: 'end', end: 'end' }[this.st.textAlign] ?? 'start';
    const esc = String(text).replace(/&/g, '&amp;').replace(/</g, '&lt;');
    this.out.push(`<text x="${x}" y="${y}" text-anchor="${anchor}" fill="${this.st.fillStyle}" style="font: ${this.st.font}" ${this.attrs()}>${esc}</text>`);
  }
  svg() {
    return `<svg xmlns="http://www.w3.org/2000/svg" width="${this.w}" height="${this.h}" viewBox="0 0 ${this.w} ${this.h}">\n${this.out.join('\n')}\n</svg>\n`;
  }
}
