// The page's panels: the summary from report.json, the field buttons with their legend, and
// the sensor list with its toggles and views.
import {area, el, percent, rgb} from './dom.js';
import {formatG} from './format.js';

export const FIELDS = [
  ['overview', 'overview'],
  ['coverage', 'coverage C'],
  ['k', 'k'],
  ['best_sensor', 'best sensor'],
  ['reason', 'reason'],
];

// H, the covered fraction and area, the counts, and what was drawn.
export function fillSummary(d) {
  const meta = d.meta, report = meta.report;
  const simplified = meta.merged_points > 0
    ? `Drawn: ${meta.triangles_drawn.toLocaleString('en')} triangles (budget ${meta.triangle_budget.toLocaleString('en')}): ` +
      `${meta.merged_points.toLocaleString('en')} task points of uncovered flat ground, one reason each, ` +
      `drawn as ${meta.merged_triangles.toLocaleString('en')} triangles of merged rectangles (same colours; a click there gives the reason only).`
    : `Drawn: every task point (${meta.triangles_drawn.toLocaleString('en')} triangles` +
      (meta.triangles_drawn > meta.triangle_budget
        ? `, above the budget of ${meta.triangle_budget.toLocaleString('en')}: no uncovered flat ground to merge).`
        : ').');
  const whileMoving = d.moving
    ? `While the view moves: a reduced model of ${d.moving.source.length.toLocaleString('en')} triangles ` +
      `(budget ${meta.moving_budget.toLocaleString('en')}; corners merged in ${formatG(meta.moving_cell, 3)} m cubes, ` +
      'each triangle in the colour of one it stands for); at rest, the whole surface.'
    : '';
  document.getElementById('summary').append(
    el('h1', {}, meta.title || 'flashcov'),
    el('table', {},
      el('tr', {}, el('th', {}, 'H'), el('td', {}, `${formatG(report.H, 6)} m² (normalized ${formatG(report.H_normalized, 3)})`)),
      el('tr', {}, el('th', {}, 'covered'), el('td', {}, `${percent(report.covered_area, report.total_area)} · ${area(report.covered_area)} of ${area(report.total_area)}`)),
      el('tr', {}, el('th', {}, 'task points'), el('td', {}, report.task_points.toLocaleString('en'))),
      el('tr', {}, el('th', {}, 'sensors'), el('td', {}, String(report.sensors.length)))),
    el('p', {class: 'note', id: 'simplified'}, simplified),
    ...(d.moving ? [el('p', {class: 'note', id: 'moving'}, whileMoving)] : []));
}

// A colour bar of `ramp` with five values between the covered points' min and max.
function legendBar(meta, ramp, heading) {
  const [a, b] = meta.covered_range.length ? meta.covered_range : [0, 0];
  const stops = ramp.map((c, i) => `${rgb(c)} ${((100 * i) / (ramp.length - 1)).toFixed(1)}%`).join(',');
  const ticks = el('div', {class: 'ticks'});
  for (let i = 0; i <= 4; ++i) ticks.append(el('span', {}, formatG(a + ((b - a) * i) / 4, 3)));
  return [el('div', {class: 'heading'}, heading),
    el('div', {class: 'bar', style: `background: linear-gradient(to right, ${stops})`}), ticks,
    el('div', {class: 'note'}, 'ends: the covered points\' min and max')];
}

// A legend line: swatch, label and, right-aligned, its share of the area.
function entry(colour, text) {
  const [label, share] = text.split('  ');
  return el('div', {class: 'entry'}, el('span', {class: 'swatch', style: `background:${rgb(colour)}`}), label,
    el('span', {class: 'share'}, share ?? ''));
}

// The legend of `field`: its colour bar or entries with their shares of the area.
function fillLegend(legend, meta, field) {
  const report = meta.report;
  const total = report.total_area;
  const notCovered = total - report.covered_area;
  legend.replaceChildren();
  const c = meta.colours;
  const reasons = meta.reasons;
  if (field === 'overview') {
    legend.append(...legendBar(meta, c.overview_ramp, `covered ${percent(report.covered_area, total)}: C = exp(−μ d_s)`));
    for (let r = 1; r < reasons.length; ++r)
      legend.append(entry(c.muted_reason[r], `not covered: ${reasons[r]}  ${percent(report.area_by_reason[reasons[r]], total)}`));
  } else if (field === 'coverage') {
    legend.append(...legendBar(meta, c.coverage_ramp, 'coverage C of covered points'));
    legend.append(entry(c.uncovered, `not covered  ${percent(notCovered, total)}`));
  } else if (field === 'k') {
    legend.append(el('div', {class: 'heading'}, 'k: sensors covering'));
    const hist = report.k_histogram;
    let top = hist.length - 1;
    while (top > 1 && !(hist[top] > 0)) --top;
    for (let k = 1; k <= Math.min(top, 8); ++k) {
      let a = hist[k];
      if (k === 8) for (let j = 9; j < hist.length; ++j) a += hist[j];
      legend.append(entry(c.k[k], `${k === 8 && top > 8 ? 'k ≥ 8' : 'k = ' + k}  ${percent(a, total)}`));
    }
    legend.append(entry(c.uncovered, `not covered  ${percent(notCovered, total)}`));
  } else if (field === 'best_sensor') {
    legend.append(el('div', {class: 'heading'}, 'best sensor of covered points (share: what each covers)'));
    report.sensors.forEach((s, i) => legend.append(entry(c.sensor[i], `sensor ${i}  ${percent(s.covered_area, total)}`)));
    legend.append(entry(c.uncovered, `not covered  ${percent(notCovered, total)}`));
  } else {
    legend.append(el('div', {class: 'heading'}, 'why (not) covered'));
    for (let r = 0; r < reasons.length; ++r)
      legend.append(entry(c.reason[r], `${reasons[r]}  ${percent(report.area_by_reason[reasons[r]], total)}`));
  }
}

// The field buttons and legend; returns setField(name), which recolours the view.
export function makeFieldPanel(d, view) {
  const buttons = {};
  const fieldBox = document.getElementById('fields');
  const legend = document.getElementById('legend');
  function setField(name) {
    if (!FIELDS.some(([f]) => f === name)) throw new Error('unknown field ' + name + ': one of ' + FIELDS.map(([f]) => f).join(', '));
    for (const [f] of FIELDS) buttons[f].classList.toggle('on', f === name);
    view.paint(name);
    fillLegend(legend, d.meta, name);
    view.render();
  }
  for (const [name, label] of FIELDS) {
    buttons[name] = el('button', {onclick: () => setField(name), 'data-field': name}, label);
    fieldBox.append(buttons[name]);
  }
  return setField;
}

// The sensor list: a toggle per sensor and one for all, each one's covered area and view, and
// the view buttons; returns setSensorVisible(i, on).
export function makeSensorPanel(d, view) {
  const meta = d.meta, report = meta.report, sensors = view.sensors;
  const sensorList = document.getElementById('sensor-list');
  const checks = [];
  const allBox = el('input', {type: 'checkbox', id: 'sensor-all'});
  function setSensorVisible(i, on) {
    if (!(i >= 0 && i < sensors.length)) throw new Error('no sensor ' + i);
    sensors[i].item.visible = !!on;
    checks[i].checked = !!on;
    allBox.checked = sensors.every((s) => s.item.visible);
    view.render();
  }
  allBox.checked = true;
  allBox.addEventListener('change', () => sensors.forEach((s, i) => setSensorVisible(i, allBox.checked)));
  sensorList.append(el('label', {class: 'row all'}, allBox, ' all sensors'));
  report.sensors.forEach((s, i) => {
    const box = el('input', {type: 'checkbox', 'data-sensor': String(i)});
    box.checked = true;
    box.addEventListener('change', () => setSensorVisible(i, box.checked));
    checks.push(box);
    sensorList.append(el('div', {class: 'row'},
      el('label', {}, box, el('span', {class: 'swatch', style: `background:${rgb(meta.colours.sensor[i])}`}), ` ${i} ${s.model}`),
      el('span', {class: 'area'}, area(s.covered_area)),
      el('button', {class: 'small', onclick: () => view.viewSensor(i), title: 'view from this sensor'}, 'view')));
  });
  document.getElementById('view-top').addEventListener('click', () => view.viewTop());
  document.getElementById('view-3d').addEventListener('click', () => view.viewOblique());
  document.getElementById('view-sensors').addEventListener('click', () => view.viewSensors());
  return setSensorVisible;
}
