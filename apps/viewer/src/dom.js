// Small helpers of the page's panels.
import {formatG} from './format.js';

export function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === 'class') e.className = v;
    else if (k === 'style') e.style.cssText = v;
    else if (k.startsWith('on')) e.addEventListener(k.slice(2), v);
    else e.setAttribute(k, v);
  }
  for (const c of children) e.append(c);
  return e;
}

export function area(m2) {
  if (m2 >= 1e6) return formatG(m2 / 1e6, 4) + ' km²';
  return Math.round(m2).toLocaleString('en') + ' m²';
}

export function percent(part, total) {
  if (!(total > 0)) return '-';
  const p = (100 * part) / total;
  if (p > 0 && p < 0.1) return '<0.1 %';
  return p.toFixed(1) + ' %';
}

// A palette colour [r, g, b] as CSS.
export function rgb(c) {
  return `rgb(${c[0]},${c[1]},${c[2]})`;
}
