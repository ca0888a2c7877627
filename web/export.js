// Exports of the page: the CLI's CSV, the plot as SVG or PNG, the scenario's TOML.
import { drawPanels, SvgContext } from './plot.js';
import { panelHeight, panelsFor } from './view.js';

const $ = (id) => document.getElementById(id);

export function download(name, blob) {
  const a = document.createElement('a');
  a.href = URL.createObjectURL(blob);
  a.download = name;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 10000);
}

export async function downloadCsv(exports, toml) {
  const estimator = $('csv-estimator').value || 'paper';
  const status = $('export-status');
  status.textContent = `writing the ${estimator} CSV…`;
  try {
    const r = await exports.request({ kind: 'csv', toml, estimator });
    if (!r) return;
    download(`tdfilter-${estimator}.csv`, new Blob([r.text], { type: 'text/csv' }));
    status.textContent = `the CSV of tdfilter simulate --estimator ${estimator} (${(r.text.length / 1e6).toFixed(1)} MB)`;
  } catch (e) {
    status.textContent = `no CSV: ${e.message}`;
  }
}

export function downloadSvg(lastRun, footer) {
  if (!lastRun) return;
  const w = $('plot').clientWidth || 900;
  const ctx = new SvgContext(w, 0);
  const info = drawPanels($('plot'), panelsFor(lastRun), [lastRun.t[0], lastRun.t[lastRun.t.length - 1]], Infinity, { panelHeight: panelHeight(), ctx, width: w, footer });
  ctx.h = info[0].size[1];
  download('tdfilter-plot.svg', new Blob([ctx.svg()], { type: 'image/svg+xml' }));
}

/** The plot as PNG at twice its size on the page, drawn again off screen with the line saying what it is of. */
export function downloadPng(lastRun, footer) {
  if (!lastRun) return;
  const w = $('plot').clientWidth || 900;
  const canvas = document.createElement('canvas');
  canvas.style.width = `${w}px`;
  const dpr = 2;
  const probe = new SvgContext(w, 0);
  const [{ size: [, h] }] = drawPanels($('plot'), panelsFor(lastRun), [lastRun.t[0], lastRun.t[lastRun.t.length - 1]], Infinity, { panelHeight: panelHeight(), ctx: probe, width: w, footer });
  canvas.width = Math.round(w * dpr);
  canvas.height = Math.round(h * dpr);
  const ctx = canvas.getContext('2d');
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  drawPanels(canvas, panelsFor(lastRun), [lastRun.t[0], lastRun.t[lastRun.t.length - 1]], Infinity, { panelHeight: panelHeight(), ctx, width: w, footer });
  canvas.toBlob((b) => download('tdfilter-plot.png', b));
}

export async function copyToml(flushWrites) {
  flushWrites();
  const text = $('toml').value;
  try {
    await navigator.clipboard.writeText(text);
  } catch {
    $('toml').select();
    document.execCommand('copy');
  }
  $('export-status').textContent = 'copied the scenario: it runs unchanged in tdfilter simulate';
}
