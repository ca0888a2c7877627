// What the plot costs Chromium's software raster (no GPU: headless, many desktops), medians
// of 15 draws, each flushed by a one-pixel getImageData, seeded data:
// * ten 1,000-point noisy polylines on a 1000 x 900 canvas stroked as a hairline (1 px), as
//   a wide line (1.8 px, the page's curves) and as the three offset hairlines plot.js's
//   strokeLine draws instead;
// * six ±2σ bands of 1,000 points filled with a vertex per point and with plot.js's
//   fillBand (a vertex every 3 px, the envelope of each bucket);
// * plot.js's drawPanels on three panels of two estimators with bands (the page's Fig. 1 view).
// Run: node web/bench/canvas.mjs
import { open } from '../test/harness.mjs';

const { base, context, close } = await open({ viewport: { width: 1366, height: 768 } });
try {
  const page = await context.newPage();
  await page.goto(base);
  const r = await page.evaluate(() => {
    const c = document.createElement('canvas');
    c.width = 1000; c.height = 900;
    document.body.appendChild(c);
    const g = c.getContext('2d');
    let seed = 12345;
    const rand = () => ((seed = (seed * 1103515245 + 12345) % 2147483648) / 2147483648);
    const curves = Array.from({ length: 10 }, (_, j) => {
      const p = new Path2D();
      for (let i = 0; i < 1000; i++) { const y = 100 + j * 70 + 30 * Math.sin(i / 7) + 30 * (rand() - 0.5); if (i) p.lineTo(i, y); else p.moveTo(i, y); }
      return p;
    });
    const median = (f) => {
      const t = [];
      for (let k = 0; k < 15; k++) {
        const s = performance.now();
        g.fillStyle = '#fff'; g.fillRect(0, 0, c.width, c.height); g.strokeStyle = '#0072B2';
        f();
        g.getImageData(0, 0, 1, 1);
        t.push(performance.now() - s);
      }
      return t.sort((a, b) => a - b)[7];
    };
    const stroke = (w) => () => { g.lineWidth = w; for (const p of curves) g.stroke(p); };
    const hairlines = (w) => () => {
      g.lineWidth = 1; const h = (w - 1) / 2;
      for (const p of curves) for (const [dx, dy] of [[-h, -h], [h, -h], [-h, h]]) { g.translate(dx, dy); g.stroke(p); g.translate(-dx, -dy); }
    };
    const walk = (from) => { let v = from; return Array.from({ length: 1000 }, () => (v += 6 * (rand() - 0.5))); };
    const bands = Array.from({ length: 6 }, (_, j) => walk(80 + j * 130));
    const fillEvery = (every) => () => {
      g.fillStyle = 'rgba(0,114,178,0.12)';
      for (const y of bands) {
        g.beginPath();
        for (let i = 0; i < 1000; i += every) { let u = Infinity; for (let k = i; k < Math.min(1000, i + every); k++) u = Math.min(u, y[k] - 40); g.lineTo(i, u); }
        for (let i = 1000 - every; i >= 0; i -= every) { let l = -Infinity; for (let k = i; k < Math.min(1000, i + every); k++) l = Math.max(l, y[k] + 40); g.lineTo(i, l); }
        g.closePath(); g.fill();
      }
    };
    return { hairline: median(stroke(1)), wide: median(stroke(1.8)), three: median(hairlines(1.8)), fillAll: median(fillEvery(1)), fill3: median(fillEvery(3)) };
  });
  console.log(`ten 1,000-point curves: hairline ${r.hairline.toFixed(1)} ms, 1.8 px wide ${r.wide.toFixed(1)} ms, three offset hairlines ${r.three.toFixed(1)} ms (${(r.wide / r.three).toFixed(1)}x less than the wide line)`);
  console.log(`six 1,000-point bands filled: a vertex per point ${r.fillAll.toFixed(1)} ms, every 3 points ${r.fill3.toFixed(1)} ms (${(r.fillAll / r.fill3).toFixed(1)}x less)`);
  const panels = await page.evaluate(async () => {
    const { drawPanels } = await import('./plot.js');
    const c = document.createElement('canvas');
    document.body.appendChild(c);
    let seed = 1;
    const rand = () => ((seed = (seed * 1103515245 + 12345) % 2147483648) / 2147483648);
    const t = Array.from({ length: 1000 }, (_, i) => i / 100);
    const walk = () => { let v = 0; return t.map(() => (v += rand() - 0.5)); };
    const spec = [0, 1, 2].map((p) => ({ title: 'a panel', yLabel: 'y', series: [
      ...(p === 0 ? [{ id: 'truth', t, y: t.map(() => 0.1), color: '#000', width: 2, label: 'truth' }] : []),
      ...['#0072B2', '#009E73'].map((color, k) => ({ id: `e${k}`, t, y: walk(), band: t.map(() => 2), color, dash: k ? [6, 3] : undefined, bandColor: 'rgba(0,114,178,0.1)', label: `estimator ${k}` })),
    ] }));
    const ms = [];
    for (let k = 0; k < 15; k++) {
      const s = performance.now();
      drawPanels(c, spec, [0, 10], Infinity, { panelHeight: 260, width: 1000 });
      c.getContext('2d').getImageData(0, 0, 1, 1);
      ms.push(performance.now() - s);
    }
    return ms.sort((a, b) => a - b)[7];
  });
  console.log(`drawPanels, three panels of two estimators with bands, 1000 px wide: ${panels.toFixed(1)} ms (drawing and raster)`);
} finally { await close(); }
