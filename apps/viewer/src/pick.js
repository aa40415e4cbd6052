// A click on the surface: the drawn triangle under the pointer and its task point's values,
// formatted as the per-point CSV formats them, in the pick panel with a marker on the point.
import * as THREE from 'three';

import {el} from './dom.js';
import {formatG} from './format.js';
import {pointMarker} from './surface.js';

const MERGED = 0xffffffff;

export class Picker {
  constructor(d, view) {
    this.d = d;
    this.view = view;
    this.pos = view.surface.geometry.getAttribute('position').array;
    this.ndc = new THREE.Vector2();
    this.raycaster = new THREE.Raycaster();
    this.box = document.getElementById('pick');
    this.marker = pointMarker(0xff00ff, 11, true);
    this.marker.visible = false;
    this.marker.renderOrder = 1;
    view.scene.add(this.marker);
    // A click: pointer up within 4 pixels of where it went down (a drag turns the view).
    let down = null;
    const canvas = view.canvas;
    canvas.addEventListener('pointerdown', (e) => (down = [e.clientX, e.clientY]));
    canvas.addEventListener('pointerup', (e) => {
      if (down && Math.hypot(e.clientX - down[0], e.clientY - down[1]) < 4) this.pick(e.clientX, e.clientY);
      down = null;
    });
  }

  // The drawn triangle nearest along the ray (Möller–Trumbore over every triangle), or -1.
  hitTriangle(x, y) {
    const pos = this.pos;
    const rect = this.view.canvas.getBoundingClientRect();
    this.ndc.set(((x - rect.left) / rect.width) * 2 - 1, -((y - rect.top) / rect.height) * 2 + 1);
    this.raycaster.setFromCamera(this.ndc, this.view.camera);
    const o = this.raycaster.ray.origin, dir = this.raycaster.ray.direction;
    const ox = o.x, oy = o.y, oz = o.z, dx = dir.x, dy = dir.y, dz = dir.z;
    let best = -1, bestT = Infinity;
    for (let i = 0, n = this.d.drawn; i < n; ++i) {
      const b = 9 * i;
      const ax = pos[b], ay = pos[b + 1], az = pos[b + 2];
      const e1x = pos[b + 3] - ax, e1y = pos[b + 4] - ay, e1z = pos[b + 5] - az;
      const e2x = pos[b + 6] - ax, e2y = pos[b + 7] - ay, e2z = pos[b + 8] - az;
      const px = dy * e2z - dz * e2y, py = dz * e2x - dx * e2z, pz = dx * e2y - dy * e2x;
      const det = e1x * px + e1y * py + e1z * pz;
      if (det > -1e-12 && det < 1e-12) continue;
      const inv = 1 / det;
      const tx = ox - ax, ty = oy - ay, tz = oz - az;
      const u = (tx * px + ty * py + tz * pz) * inv;
      if (u < 0 || u > 1) continue;
      const qx = ty * e1z - tz * e1y, qy = tz * e1x - tx * e1z, qz = tx * e1y - ty * e1x;
      const v = (dx * qx + dy * qy + dz * qz) * inv;
      if (v < 0 || u + v > 1) continue;
      const t = (e2x * qx + e2y * qy + e2z * qz) * inv;
      if (t > 0 && t < bestT) bestT = t, best = i;
    }
    return best;
  }

  // The drawn triangle of a task point, or -1 (merged).
  drawnOf(taskPoint) {
    const d = this.d;
    if (!d.point) return taskPoint < d.drawn ? taskPoint : -1;
    let a = 0, b = d.drawn - d.meta.merged_triangles;
    while (a < b) {
      const m = (a + b) >> 1;
      if (d.point[m] < taskPoint) a = m + 1;
      else b = m;
    }
    return a < d.drawn && d.point[a] === taskPoint ? a : -1;
  }

  // Task point values of drawn triangle i as the per-point CSV writes them.
  valuesOf(i) {
    const d = this.d, meta = d.meta;
    const tp = d.point ? d.point[i] : i;
    const reason = meta.reasons[d.reason[i]] ?? '';
    if (tp === MERGED)
      return {task_point: null, merged: true, coverage: null, k: '0', best_sensor: null, reason, position: null};
    const v = d.vertices, tri = d.triangles, o = meta.origin;
    const position = [0, 1, 2].map((k) => {
      const c = (v[3 * tri[3 * i] + k] + v[3 * tri[3 * i + 1] + k] + v[3 * tri[3 * i + 2] + k]) / 3;
      return formatG(c + o[k], 15);
    });
    return {
      task_point: String(tp),
      coverage: formatG(d.coverage[i], 10),
      k: String(d.k[i]),
      best_sensor: String(d.cell[i] - 1),
      reason,
      position,
    };
  }

  // The values pick shows for a task point, wherever it is on the screen (null when merged).
  values(taskPoint) {
    const i = this.drawnOf(taskPoint);
    return i < 0 ? null : this.valuesOf(i);
  }

  centroidLocal(i) {
    const v = this.d.vertices, tri = this.d.triangles, centre = this.view.centre;
    return [0, 1, 2].map((k) => (v[3 * tri[3 * i] + k] + v[3 * tri[3 * i + 1] + k] + v[3 * tri[3 * i + 2] + k]) / 3 - centre[k]);
  }

  // The page pixel of a task point's centroid, null when merged.
  screenPosition(taskPoint) {
    const i = this.drawnOf(taskPoint);
    if (i < 0) return null;
    const p = new THREE.Vector3(...this.centroidLocal(i)).project(this.view.camera);
    const rect = this.view.canvas.getBoundingClientRect();
    return [rect.left + ((p.x + 1) / 2) * rect.width, rect.top + ((1 - p.y) / 2) * rect.height];
  }

  // The task point under page pixel (x, y): its values in the panel and returned, null off the
  // surface.
  pick(x, y) {
    const i = this.hitTriangle(x, y);
    const box = this.box, marker = this.marker;
    box.replaceChildren();
    if (i < 0) {
      marker.visible = false;
      box.append(el('div', {class: 'note'}, 'no surface under the pointer'));
      this.view.render();
      return null;
    }
    const r = this.valuesOf(i);
    marker.position.set(...this.centroidLocal(i));
    marker.visible = true;
    const rows = r.merged
      ? [['task point', 'merged ground'], ['k', r.k], ['reason', r.reason]]
      : [['task point', r.task_point], ['position', r.position.join(', ')], ['coverage', r.coverage],
        ['k', r.k], ['best sensor', r.best_sensor], ['reason', r.reason]];
    const table = el('table', {});
    for (const [k, v] of rows) table.append(el('tr', {}, el('th', {}, k), el('td', {'data-key': k.replace(' ', '_')}, v)));
    box.append(table);
    if (r.merged) box.append(el('div', {class: 'note'}, 'uncovered flat ground merged for drawing: the per-point CSV has each point'));
    this.view.render();
    return r;
  }
}
