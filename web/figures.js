// The page's two result figures besides the panels: the delay's profile likelihood and
// the final estimates over many seeds, each with real axes (ticks, labels on both).
import { fmt, niceTicks } from './plot.js';
import { STYLE, symbol } from './view.js';

const FONT = '12px system-ui, sans-serif';
const HEIGHT = 260; // CSS pixels

/**
 * Size `c` for a drawing `width` CSS pixels wide (its own width on the page unless given)
 * at `scale` device pixels per CSS pixel (the screen's, unless given: 2 for an export),
 * and its 2D context drawing in CSS pixels: [context, width, height].
 */
function sized(c, { width, scale } = {}) {
  const W = Math.round(width ?? (c.clientWidth || 960));
  const s = scale ?? (window.devicePixelRatio || 1);
  const [bw, bh] = [Math.round(W * s), Math.round(HEIGHT * s)];
  if (c.width !== bw) c.width = bw;
  if (c.height !== bh) c.height = bh;
  if (c.isConnected) c.style.height = `${HEIGHT}px`;
  const g = c.getContext('2d');
  g.setTransform(s, 0, 0, s, 0, 0);
  return [g, W, HEIGHT];
}
const color = (variant) => STYLE[variant]?.color ?? '#333';

/** Axes of a data box: ticks and labels on x (below) and y (left), grid lines, a frame. */
function axes(g, box, [x0, x1], [y0, y1], xLabel, yLabel, yTicks = niceTicks(y0, y1, 5)) {
  const { x, y, w, h } = box;
  const px = (v) => x + ((v - x0) / (x1 - x0)) * w;
  const py = (v) => y + h - ((v - y0) / (y1 - y0)) * h;
  g.font = FONT; g.lineWidth = 1; g.setLineDash([]);
  g.strokeStyle = '#e6e6e6'; g.fillStyle = '#444';
  for (const v of niceTicks(x0, x1, Math.max(3, Math.floor(w / 80)))) {
    g.beginPath(); g.moveTo(px(v), y); g.lineTo(px(v), y + h); g.stroke();
    g.textAlign = 'center'; g.fillText(fmt(v), px(v), y + h + 15);
  }
  for (const v of yTicks) {
    g.beginPath(); g.moveTo(x, py(v)); g.lineTo(x + w, py(v)); g.stroke();
    g.textAlign = 'right'; g.fillText(fmt(v), x - 6, py(v) + 4);
  }
  g.strokeStyle = '#888'; g.strokeRect(x, y, w, h);
  g.textAlign = 'center'; g.fillText(xLabel, x + w / 2, y + h + 32);
  if (yLabel) {
    g.save(); g.translate(x - 48, y + h / 2); g.rotate(-Math.PI / 2); g.fillText(yLabel, 0, 0); g.restore();
  }
  return { px, py };
}

/** The profile log-likelihood of a delay (h, or the input's dead time τ): the curve, the 95 % threshold, the interval, the true value; titled. */
export function drawProfile(c, p, caption, size) {
  const [g, W, H] = sized(c, size);
  g.fillStyle = '#fff'; g.fillRect(0, 0, W, H);
  const [sym, noun] = p.kind === 'input' ? ['τ', 'the input\'s dead time τ'] : ['h', 'the delay h'];
  g.font = '13px system-ui, sans-serif'; g.fillStyle = '#222'; g.textAlign = 'left';
  const title = `profile log-likelihood of ${noun} (${p.estimator}), clipped at 12 below its maximum`;
  g.fillText(g.measureText(title).width <= W - 16 ? title : `profile log-likelihood of ${sym}, clipped at −12`, 8, 16);
  const box = { x: 66, y: 28, w: W - 66 - 18, h: H - 28 - 44 };
  const top = Math.max(...p.loglik.filter(Number.isFinite));
  const [lo, hi] = [p.grid[0], p.grid[p.grid.length - 1]];
  const floor = -12;
  const { px, py } = axes(g, box, [lo, hi], [floor, 0.5], `candidate ${sym}`, 'log-lik. − max', [0, -2, -4, -6, -8, -10, -12]);
  g.save(); g.beginPath(); g.rect(box.x, box.y, box.w, box.h); g.clip();
  g.fillStyle = 'rgba(0,114,178,0.15)';
  const a = Number.isNaN(p.lower) ? lo : p.lower;
  const b = Number.isNaN(p.upper) ? hi : p.upper;
  g.fillRect(px(a), box.y, px(b) - px(a), box.h);
  g.strokeStyle = '#777'; g.setLineDash([4, 4]);
  g.beginPath(); g.moveTo(box.x, py(-1.92)); g.lineTo(box.x + box.w, py(-1.92)); g.stroke();
  g.strokeStyle = '#000'; g.setLineDash([2, 3]); g.lineWidth = 1.5;
  g.beginPath(); g.moveTo(px(p.truth), box.y); g.lineTo(px(p.truth), box.y + box.h); g.stroke();
  g.setLineDash([]); g.strokeStyle = '#0072B2'; g.lineWidth = 2;
  g.beginPath();
  let pen = false;
  p.grid.forEach((h, i) => {
    const l = p.loglik[i];
    if (!Number.isFinite(l)) { pen = false; return; }
    const Y = py(Math.max(l - top, floor));
    if (pen) g.lineTo(px(h), Y); else { g.moveTo(px(h), Y); pen = true; }
  });
  g.stroke();
  g.restore();
  c.setAttribute('aria-label', `profile log-likelihood of ${noun} over ${fmt(lo)} to ${fmt(hi)} (clipped at 12 below its maximum): ${caption}`);
}

/**
 * The final estimate of the first identified component over many seeds, a row of dots per
 * estimator against the truth (estimates off the range as a count at the edge); returns the
 * caption: per estimator the median estimate and in how many seeds the truth lies within its
 * own ±2σ.
 */
export function drawSeeds(c, r, size) {
  const [g, W, H] = sized(c, size);
  g.fillStyle = '#fff'; g.fillRect(0, 0, W, H);
  const rows = r.variants.length;
  const box = { x: 130, y: 12, w: W - 130 - 18, h: H - 12 - 44 };
  const finite = (xs) => xs.filter(Number.isFinite).sort((u, v) => u - v);
  const median = (xs) => { const f = finite(xs); return f.length ? f[Math.floor(f.length / 2)] : NaN; };
  // the range: the truth ± 4 median σ of the sharpest estimator whose dots cover the truth
  const spread = r.variants.map((_, j) => median(r.sd[j]));
  const covered = r.variants.map((_, j) => r.est[j].filter((v, k) => Math.abs(v - r.truth) <= 2 * r.sd[j][k]).length);
  const best = spread.map((s, j) => [s, j]).filter(([s, j]) => Number.isFinite(s) && covered[j] >= 0.5 * r.seeds).sort((u, v) => u[0] - v[0])[0];
  const pooled = finite(r.est.flat());
  const half = best ? Math.max(4 * best[0], 1e-9) : Math.max(Math.abs(pooled[Math.floor(0.9 * pooled.length)] - r.truth), Math.abs(pooled[Math.floor(0.1 * pooled.length)] - r.truth), 1e-9) * 1.1;
  const [x0, x1] = [r.truth - half, r.truth + half];
  const sym = r.parameter ? symbol(r.name) : `the error ${r.name} − m_${r.name}`;
  const { px } = axes(g, box, [x0, x1], [0, rows], `final estimate of ${sym} (T) over ${r.seeds} seeds`, '', []);
  const rowY = (j) => box.y + ((j + 0.5) / rows) * box.h;
  g.strokeStyle = '#000'; g.setLineDash([2, 3]); g.lineWidth = 1.5;
  g.beginPath(); g.moveTo(px(r.truth), box.y); g.lineTo(px(r.truth), box.y + box.h); g.stroke(); g.setLineDash([]);
  const lines = [];
  r.variants.forEach((v, j) => {
    g.fillStyle = color(v);
    let below = 0, above = 0, failed = 0;
    r.est[j].forEach((e, k) => {
      if (!Number.isFinite(e)) { failed += 1; return; }
      if (e < x0) { below += 1; return; }
      if (e > x1) { above += 1; return; }
      const jitter = ((k * 0.6180339887) % 1 - 0.5) * (box.h / rows) * 0.6;
      g.beginPath(); g.arc(px(e), rowY(j) + jitter, 2.5, 0, 2 * Math.PI); g.fill();
    });
    g.font = FONT; g.textAlign = 'right'; g.fillStyle = '#222';
    g.fillText(v, box.x - 8, rowY(j) + 4);
    g.fillStyle = color(v);
    if (below) { g.textAlign = 'left'; g.fillText(`◀ ${below}`, box.x + 3, rowY(j) - 8); }
    if (above) { g.textAlign = 'right'; g.fillText(`${above} ▶`, box.x + box.w - 3, rowY(j) - 8); }
    const m = median(r.est[j]);
    lines.push(`${v}: median ${Number.isFinite(m) ? m.toPrecision(3) : '–'}; the truth within its own ±2σ in ${covered[j]} of ${r.seeds} seeds${failed ? `; ${failed} runs failed or diverged` : ''}${below + above ? `; ${below + above} off this range (counted at its edges)` : ''}`);
  });
  const caption = [`${sym} = ${r.truth} (dotted) over seeds 1..${r.seeds}, ${(r.ms / 1000).toFixed(1)} s:`, ...lines].join('\n');
  c.setAttribute('aria-label', caption);
  return caption;
}
