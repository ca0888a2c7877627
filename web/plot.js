// A small canvas plotter: stacked panels with labelled axes, ±2σ bands and a legend.

const PAD = { left: 78, right: 16, top: 30, bottom: 40 };

function niceTicks(lo, hi, count = 6) {
  const span = hi - lo || 1;
  const raw = span / count;
  const mag = 10 ** Math.floor(Math.log10(raw));
  const step = [1, 2, 2.5, 5, 10].map((f) => f * mag).find((s) => span / s <= count) || 10 * mag;
  const ticks = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) ticks.push(Math.abs(v) < step * 1e-9 ? 0 : v);
  return ticks;
}

function fmt(v) {
  const a = Math.abs(v);
  if (a !== 0 && (a >= 1e5 || a < 1e-3)) return v.toExponential(1);
  return String(Number(v.toPrecision(6)));
}

function extent(arrays) {
  let lo = Infinity, hi = -Infinity;
  for (const a of arrays) for (const v of a) if (Number.isFinite(v)) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
  if (!Number.isFinite(lo)) return [-1, 1];
  const pad = (hi - lo) * 0.06 || Math.max(Math.abs(hi), 1) * 0.1;
  return [lo - pad, hi + pad];
}

function panel(ctx, box, spec) {
  const { x, y, w, h } = box;
  const [x0, x1] = spec.xRange;
  const [y0, y1] = spec.yRange;
  const px = (t) => x + ((t - x0) / (x1 - x0)) * w;
  const py = (v) => y + h - ((v - y0) / (y1 - y0)) * h;
  ctx.save();
  ctx.font = '13px system-ui, sans-serif';
  ctx.fillStyle = '#222';
  ctx.fillText(spec.title, x, y - 10);
  ctx.strokeStyle = '#e6e6e6';
  ctx.lineWidth = 1;
  ctx.fillStyle = '#444';
  ctx.font = '12px system-ui, sans-serif';
  for (const t of niceTicks(x0, x1, 10)) {
    ctx.beginPath(); ctx.moveTo(px(t), y); ctx.lineTo(px(t), y + h); ctx.stroke();
    ctx.textAlign = 'center'; ctx.fillText(fmt(t), px(t), y + h + 15);
  }
  for (const v of niceTicks(y0, y1, 5)) {
    ctx.beginPath(); ctx.moveTo(x, py(v)); ctx.lineTo(x + w, py(v)); ctx.stroke();
    ctx.textAlign = 'right'; ctx.fillText(fmt(v), x - 6, py(v) + 4);
  }
  ctx.strokeStyle = '#888';
  ctx.strokeRect(x, y, w, h);
  ctx.textAlign = 'center';
  ctx.fillText('t', x + w / 2, y + h + 32);
  ctx.save();
  ctx.translate(x - 60, y + h / 2); ctx.rotate(-Math.PI / 2);
  ctx.fillText(spec.yLabel, 0, 0);
  ctx.restore();

  ctx.beginPath(); ctx.rect(x, y, w, h); ctx.clip();
  const tMax = spec.tMax ?? Infinity;
  for (const s of spec.series) {
    const n = s.t.length;
    if (s.band) {
      ctx.fillStyle = s.bandColor;
      let open = false;
      const flush = (i0, i1) => {
        if (i1 <= i0) return;
        ctx.beginPath();
        for (let i = i0; i < i1; i++) ctx.lineTo(px(s.t[i]), py(s.y[i] + s.band[i]));
        for (let i = i1 - 1; i >= i0; i--) ctx.lineTo(px(s.t[i]), py(s.y[i] - s.band[i]));
        ctx.closePath(); ctx.fill();
      };
      let start = 0;
      for (let i = 0; i <= n; i++) {
        const ok = i < n && s.t[i] <= tMax && Number.isFinite(s.y[i]) && Number.isFinite(s.band[i]);
        if (ok && !open) { start = i; open = true; }
        if (!ok && open) { flush(start, i); open = false; }
      }
    }
    ctx.strokeStyle = s.color;
    ctx.lineWidth = s.width ?? 1.8;
    ctx.setLineDash(s.dash ?? []);
    ctx.beginPath();
    let pen = false;
    for (let i = 0; i < n; i++) {
      if (s.t[i] > tMax || !Number.isFinite(s.y[i])) { pen = false; continue; }
      const X = px(s.t[i]), Y = Math.max(-1e6, Math.min(1e6, py(s.y[i])));
      if (pen) ctx.lineTo(X, Y); else { ctx.moveTo(X, Y); pen = true; }
    }
    ctx.stroke();
    ctx.setLineDash([]);
  }
  ctx.restore();

  if (spec.legend) {
    ctx.save();
    ctx.font = '12px system-ui, sans-serif';
    const rows = spec.series.filter((s) => s.label);
    const lw = Math.max(...rows.map((s) => ctx.measureText(s.label).width)) + 40;
    const lx = x + w - lw - 8, ly = y + 8;
    ctx.fillStyle = 'rgba(255,255,255,0.9)'; ctx.strokeStyle = '#aaa';
    ctx.fillRect(lx, ly, lw, rows.length * 18 + 8); ctx.strokeRect(lx, ly, lw, rows.length * 18 + 8);
    rows.forEach((s, i) => {
      const yy = ly + 16 + i * 18;
      if (s.band) { ctx.fillStyle = s.bandColor; ctx.fillRect(lx + 6, yy - 7, 24, 10); }
      ctx.strokeStyle = s.color; ctx.lineWidth = 2; ctx.setLineDash(s.dash ?? []);
      ctx.beginPath(); ctx.moveTo(lx + 6, yy - 2); ctx.lineTo(lx + 30, yy - 2); ctx.stroke(); ctx.setLineDash([]);
      ctx.fillStyle = '#222'; ctx.textAlign = 'left'; ctx.fillText(s.label, lx + 36, yy + 2);
    });
    ctx.restore();
  }
}

/** Draw stacked panels: [{title, yLabel, series, yRange?, legend}] sharing the time axis. */
export function drawPanels(canvas, panels, xRange, tMax) {
  const dpr = window.devicePixelRatio || 1;
  const cssW = canvas.clientWidth || canvas.width;
  const cssH = Math.round(cssW * 0.75);
  canvas.width = Math.round(cssW * dpr);
  canvas.height = Math.round(cssH * dpr);
  const ctx = canvas.getContext('2d');
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  ctx.fillStyle = '#fff';
  ctx.fillRect(0, 0, cssW, cssH);
  const ph = cssH / panels.length;
  panels.forEach((p, i) => {
    const box = { x: PAD.left, y: i * ph + PAD.top, w: cssW - PAD.left - PAD.right, h: ph - PAD.top - PAD.bottom };
    const yRange = p.yRange ?? extent(p.series.flatMap((s) => (s.band ? [s.y.map((v, k) => v + s.band[k]), s.y.map((v, k) => v - s.band[k])] : [s.y])));
    panel(ctx, box, { ...p, xRange, yRange, tMax });
  });
}
