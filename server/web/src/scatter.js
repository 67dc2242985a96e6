// A scatter plot drawn as SVG by hand: linear axes with "nice" ticks, one circle per point.
import { num } from './util.js';

const kSvg = 'http://www.w3.org/2000/svg';

function s(tag, attrs = {}, text) {
  const el = document.createElementNS(kSvg, tag);
  for (const [k, v] of Object.entries(attrs)) el.setAttribute(k, String(v));
  if (text !== undefined) el.textContent = text;
  return el;
}

/** Ticks of [lo, hi] at 1, 2 or 5 × 10^k, about `count` of them. */
export function niceTicks(lo, hi, count = 5) {
  if (!(hi > lo)) return [lo];
  const raw = (hi - lo) / count;
  const mag = 10 ** Math.floor(Math.log10(raw));
  const step = [1, 2, 5, 10].map((m) => m * mag).find((st) => st >= raw);
  const ticks = [];
  for (let t = Math.ceil(lo / step) * step; t <= hi + step * 1e-9; t += step) ticks.push(Number(t.toPrecision(12)));
  return ticks;
}

/** The plot of points [{x, y, id}] with axis labels; `onPick(point)` on a click. */
export function scatterPlot(points, xLabel, yLabel, onPick) {
  const W = 560, H = 360, L = 70, R = 20, T = 20, B = 50;
  const svg = s('svg', { viewBox: `0 0 ${W} ${H}`, width: W, height: H, class: 'scatter', role: 'img' });
  if (!points.length) {
    svg.append(s('text', { x: W / 2, y: H / 2, 'text-anchor': 'middle', class: 'muted' }, 'no job has both values yet'));
    return svg;
  }
  const range = (vals) => {
    let lo = Math.min(...vals), hi = Math.max(...vals);
    if (lo === hi) { const d = Math.abs(lo) * 0.1 || 1; lo -= d; hi += d; }
    const pad = (hi - lo) * 0.05;
    return [lo - pad, hi + pad];
  };
  const [x0, x1] = range(points.map((p) => p.x));
  const [y0, y1] = range(points.map((p) => p.y));
  const X = (x) => L + ((x - x0) / (x1 - x0)) * (W - L - R);
  const Y = (y) => H - B - ((y - y0) / (y1 - y0)) * (H - T - B);
  svg.append(s('rect', { x: L, y: T, width: W - L - R, height: H - T - B, class: 'frame' }));
  for (const t of niceTicks(x0, x1)) {
    svg.append(s('line', { x1: X(t), x2: X(t), y1: H - B, y2: H - B + 5, class: 'tick' }));
    svg.append(s('text', { x: X(t), y: H - B + 18, 'text-anchor': 'middle' }, num(t, 3)));
  }
  for (const t of niceTicks(y0, y1)) {
    svg.append(s('line', { x1: L - 5, x2: L, y1: Y(t), y2: Y(t), class: 'tick' }));
    svg.append(s('text', { x: L - 8, y: Y(t) + 4, 'text-anchor': 'end' }, num(t, 3)));
  }
  svg.append(s('text', { x: L + (W - L - R) / 2, y: H - 10, 'text-anchor': 'middle', class: 'axis' }, xLabel));
  svg.append(s('text', { x: 16, y: T + (H - T - B) / 2, 'text-anchor': 'middle', class: 'axis',
    transform: `rotate(-90 16 ${T + (H - T - B) / 2})` }, yLabel));
  for (const p of points) {
    const c = s('circle', { cx: X(p.x), cy: Y(p.y), r: 5, class: 'point' });
    c.append(s('title', {}, `${xLabel} ${num(p.x)}, ${yLabel} ${num(p.y)} (job ${p.id.slice(0, 10)})`));
    if (onPick) c.addEventListener('click', () => onPick(p));
    svg.append(c);
  }
  return svg;
}
