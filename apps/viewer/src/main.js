// The page of flashcov's `viewer` output (apps/viewer/README.md): the task-point surface coloured
// by a field, the sensors with their sensing regions D_E, a summary from report.json and the
// values of a clicked point as the per-point CSV writes them. Reads window.flashcovViewerData
// (viewer_data.js, loaded before this script).
import * as THREE from 'three';
import {OrbitControls} from 'three/addons/controls/OrbitControls.js';

import {formatG} from './format.js';

const FIELDS = [
  ['overview', 'overview'],
  ['coverage', 'coverage C'],
  ['k', 'k'],
  ['best_sensor', 'best sensor'],
  ['reason', 'reason'],
];
const MERGED = 0xffffffff;
const t0 = performance.now();

// ---- Data ----

function fromBase64(b64) {
  if (Uint8Array.fromBase64) return Uint8Array.fromBase64(b64);
  const bin = atob(b64);
  const out = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; ++i) out[i] = bin.charCodeAt(i);
  return out;
}

// An array of viewer_data.js ({bytes, chunks}: base64 of zlib streams) as an ArrayBuffer.
async function inflate(array) {
  const out = new Uint8Array(array.bytes);
  let at = 0;
  for (let c = 0; c < array.chunks.length; ++c) {
    const stream = new Blob([fromBase64(array.chunks[c])]).stream().pipeThrough(new DecompressionStream('deflate'));
    const piece = new Uint8Array(await new Response(stream).arrayBuffer());
    out.set(piece, at);
    at += piece.length;
    array.chunks[c] = null;  // the text is no longer needed
  }
  if (at !== array.bytes) throw new Error(`viewer_data.js: an array holds ${at} bytes, not ${array.bytes}`);
  return out.buffer;
}

async function load() {
  const raw = window.flashcovViewerData;
  if (!raw) throw new Error('viewer_data.js is missing or did not load (it must lie beside viewer.html)');
  const a = raw.arrays;
  const names = Object.keys(a);
  const buffers = [];
  for (const n of names) buffers.push(await inflate(a[n]));  // one at a time: faster than all at once
  const bytes = (name) => {
    const i = names.indexOf(name);
    return i < 0 ? null : buffers[i];
  };
  const d = {
    meta: raw.meta,
    vertices: new Float64Array(bytes('vertices')),
    triangles: new Uint32Array(bytes('triangles')),
    wire: new Float32Array(bytes('wire')),
    coverage: new Float64Array(bytes('coverage')),
    cell: new Uint16Array(bytes('cell')),
    k: new Uint16Array(bytes('k')),
    reason: new Uint8Array(bytes('reason')),
  };
  const point = bytes('point');
  d.point = point ? new Uint32Array(point) : null;
  d.drawn = d.triangles.length / 3;
  // The reduced model drawn while the camera moves (absent within its budget).
  const movingSource = bytes('moving_source');
  d.moving = movingSource
    ? {vertices: new Float64Array(bytes('moving_vertices')), triangles: new Uint32Array(bytes('moving_triangles')),
      source: new Uint32Array(movingSource)}
    : null;
  return d;
}

// ---- Colours (viewer_data.js carries the palettes and ramps of engine/base/palette.h) ----

function rampIndex(v, lo, hi, n) {
  const s = hi > lo ? Math.min(1, Math.max(0, (v - lo) / (hi - lo))) : 1;
  return Math.min(n - 1, Math.round(s * (n - 1)));
}

function makeColourOf(d, field) {
  const c = d.meta.colours;
  const [lo, hi] = d.meta.covered_range.length ? d.meta.covered_range : [0, 0];
  const grey = c.uncovered;
  const reasonTone = (palette, r) => (r < palette.length ? palette[r] : grey);
  switch (field) {
    case 'overview':
      return (i) => d.k[i] > 0 ? c.overview_ramp[rampIndex(d.coverage[i], lo, hi, c.overview_ramp.length)]
                               : reasonTone(c.muted_reason, d.reason[i]);
    case 'coverage':
      return (i) => d.k[i] > 0 ? c.coverage_ramp[rampIndex(d.coverage[i], lo, hi, c.coverage_ramp.length)] : grey;
    case 'k':
      return (i) => d.k[i] > 0 ? c.k[Math.min(d.k[i], 8)] : grey;
    case 'best_sensor':
      return (i) => d.k[i] > 0 && d.cell[i] > 0 ? c.sensor[d.cell[i] - 1] : grey;
    case 'reason':
      return (i) => reasonTone(c.reason, d.reason[i]);
  }
  throw new Error('unknown field ' + field);
}

// ---- Scene ----

const vertexShader = `
attribute vec3 color;
varying vec3 vColor;
varying vec3 vView;
void main() {
  vColor = color;
  vec4 mv = modelViewMatrix * vec4(position, 1.0);
  vView = mv.xyz;
  gl_Position = projectionMatrix * mv;
}`;
// Flat shading from the face's own normal (derivatives), lit from above and from the camera so
// that walls, roofs and ground stay apart while the field's colour stays readable.
const fragmentShader = `
varying vec3 vColor;
varying vec3 vView;
uniform vec3 upView;
void main() {
  vec3 n = normalize(cross(dFdx(vView), dFdy(vView)));
  float head = abs(n.z);
  float sky = abs(dot(n, upView));
  float shade = 0.62 + 0.22 * head + 0.16 * sky;
  gl_FragColor = vec4(vColor * shade, 1.0);
}`;

// Triangles (vertices: local, double; three indices each) as one mesh, re-centred in float32,
// with one colour per triangle (`paint`).
function buildSurface(v, tri, centre) {
  const n = tri.length / 3;
  const pos = new Float32Array(9 * n);
  for (let i = 0; i < 3 * n; ++i) {
    const j = 3 * tri[i];
    pos[3 * i] = v[j] - centre[0];
    pos[3 * i + 1] = v[j + 1] - centre[1];
    pos[3 * i + 2] = v[j + 2] - centre[2];
  }
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute('position', new THREE.BufferAttribute(pos, 3));
  const colour = new THREE.BufferAttribute(new Uint8Array(9 * n), 3, true);
  geometry.setAttribute('color', colour);
  geometry.computeBoundingSphere();
  const material = new THREE.ShaderMaterial({
    vertexShader, fragmentShader, side: THREE.DoubleSide,
    uniforms: {upView: {value: new THREE.Vector3(0, 0, 1)}},
  });
  return new THREE.Mesh(geometry, material);
}

// Colours the mesh's triangles by `field`; triangle i takes drawn triangle source[i]'s colour
// (the identity when source is null).
function paint(mesh, d, field, source = null) {
  const colourOf = makeColourOf(d, field);
  const attr = mesh.geometry.getAttribute('color');
  const out = attr.array;
  const n = out.length / 9;
  for (let i = 0; i < n; ++i) {
    const c = colourOf(source ? source[i] : i);
    for (let k = 0; k < 9; k += 3) {
      out[9 * i + k] = c[0];
      out[9 * i + k + 1] = c[1];
      out[9 * i + k + 2] = c[2];
    }
  }
  attr.needsUpdate = true;
}

function rgb(c) {
  return `rgb(${c[0]},${c[1]},${c[2]})`;
}

function buildSensors(d, centre) {
  const group = new THREE.Group();
  const sensors = [];
  // The arrows scale with the sensing regions (their median wireframe extent); the markers are
  // points of a fixed size on the screen, whatever the scene's size.
  const reach = d.meta.sensors.map((s) => {
    const box = new THREE.Box3();
    for (let j = s.wire_first; j < s.wire_first + s.wire_count; ++j)
      box.expandByPoint(new THREE.Vector3(d.wire[3 * j], d.wire[3 * j + 1], d.wire[3 * j + 2]));
    return box.getSize(new THREE.Vector3()).length();
  });
  const extents = [...reach].sort((a, b) => a - b);
  const size = 0.04 * (extents.length ? extents[extents.length >> 1] : radiusOf(d) * 0.01);
  d.meta.sensors.forEach((s, i) => {
    const colour = new THREE.Color().setRGB(...d.meta.colours.sensor[i].map((x) => x / 255), THREE.SRGBColorSpace);
    const first = s.wire_first, count = s.wire_count;
    const wirePos = new Float32Array(3 * count);
    for (let j = 0; j < count; ++j)
      for (let k = 0; k < 3; ++k) wirePos[3 * j + k] = d.wire[3 * (first + j) + k] - centre[k];
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.BufferAttribute(wirePos, 3));
    const wire = new THREE.LineSegments(g, new THREE.LineBasicMaterial({color: colour}));
    const p = new THREE.Vector3(s.position[0] - centre[0], s.position[1] - centre[1], s.position[2] - centre[2]);
    const marker = pointMarker(colour, 9);
    marker.position.copy(p);
    const r = s.rotation;  // world from sensor, row-major: the boresight is its third column
    const boresight = new THREE.Vector3(r[2], r[5], r[8]);
    const arrow = new THREE.ArrowHelper(boresight, p, 6 * size, colour.getHex(), 2 * size, size);
    const item = new THREE.Group();
    item.add(wire, marker, arrow);
    group.add(item);
    sensors.push({item, position: p, boresight, reach: reach[i]});
  });
  return {group, sensors};
}

// A point drawn as a square of `px` pixels at any distance.
function pointMarker(colour, px, onTop = false) {
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.BufferAttribute(new Float32Array(3), 3));
  return new THREE.Points(g, new THREE.PointsMaterial({color: colour, size: px, sizeAttenuation: false, depthTest: !onTop}));
}

function radiusOf(d) {
  const lo = d.meta.bounds_min, hi = d.meta.bounds_max;
  return 0.5 * Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]) || 1;
}

// ---- Page ----

function el(tag, attrs = {}, ...children) {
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

function area(m2) {
  if (m2 >= 1e6) return formatG(m2 / 1e6, 4) + ' km²';
  return Math.round(m2).toLocaleString('en') + ' m²';
}

function percent(part, total) {
  if (!(total > 0)) return '-';
  const p = (100 * part) / total;
  if (p > 0 && p < 0.1) return '<0.1 %';
  return p.toFixed(1) + ' %';
}

async function main() {
  const d = await load();
  const meta = d.meta, report = meta.report;
  const tDecoded = performance.now();
  const lo = meta.bounds_min, hi = meta.bounds_max;
  const centre = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2])];
  const radius = radiusOf(d);

  const canvas = document.getElementById('view');
  const renderer = new THREE.WebGLRenderer({canvas, antialias: false, preserveDrawingBuffer: true});
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  renderer.setClearColor(0xffffff, 1);
  const scene = new THREE.Scene();
  const camera = new THREE.PerspectiveCamera(45, 1, radius * 1e-4, radius * 20);
  camera.up.set(0, 0, 1);
  const controls = new OrbitControls(camera, canvas);
  controls.enableDamping = false;
  controls.screenSpacePanning = true;

  const surface = buildSurface(d.vertices, d.triangles, centre);
  scene.add(surface);
  // While the view changes, the reduced model stands in for the surface; REST_MS after the last
  // change the whole surface is drawn again.
  const motion = d.moving ? buildSurface(d.moving.vertices, d.moving.triangles, centre) : null;
  if (motion) {
    motion.material = surface.material;
    motion.visible = false;
    scene.add(motion);
  }
  const REST_MS = 250;
  const {group: sensorGroup, sensors} = buildSensors(d, centre);
  scene.add(sensorGroup);

  let field = 'overview';
  function paintAll() {
    paint(surface, d, field);
    if (motion) paint(motion, d, field, d.moving.source);
  }
  paintAll();

  function resize() {
    const w = window.innerWidth, h = window.innerHeight;
    renderer.setSize(w, h, false);
    canvas.style.width = w + 'px';
    canvas.style.height = h + 'px';
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
    render();
  }
  let pending = false;
  let started = false;  // no frame before the page is set up: one first frame
  let restTimer = 0;
  let lastFrame = '';  // what the last frame drew: 'moving' (the reduced model) or 'whole'
  const frameCount = {moving: 0, whole: 0};

  // A frame: of the whole surface, or with `moving` of the reduced model where there is one.
  function render(moving = false) {
    if (!started) return;
    const reduced = moving && motion !== null;
    lastFrame = reduced ? 'moving' : 'whole';
    ++frameCount[lastFrame];
    surface.visible = !reduced;
    if (motion) motion.visible = reduced;
    camera.updateMatrixWorld();  // the view's own matrix for the light, not the last frame's
    surface.material.uniforms.upView.value.set(0, 0, 1).transformDirection(camera.matrixWorldInverse);
    renderer.render(scene, camera);
  }
  // The view changed (orbit, pan, zoom): a frame of the reduced model on the next animation
  // frame, and one of the whole surface once the view has rested for REST_MS.
  function requestRender() {
    if (motion) {
      clearTimeout(restTimer);
      restTimer = setTimeout(() => render(false), REST_MS);
    }
    if (pending) return;
    pending = true;
    requestAnimationFrame(() => {
      pending = false;
      render(true);
    });
  }
  controls.addEventListener('change', () => {
    if (!placing) requestRender();
  });
  // A view set from the page (the view buttons, the test hooks): a frame of the whole surface.
  let placing = false;
  function placeCamera() {
    placing = true;
    controls.update();
    placing = false;
    clearTimeout(restTimer);
    render();
  }

  // The distance at which the box of half-sizes (hx, hy) fills the view (vertical fov, aspect).
  function fitDistance(hx, hy) {
    const t = Math.tan((camera.fov * Math.PI) / 360);
    return Math.max(hy / t, hx / (t * camera.aspect));
  }
  const half = [0.5 * (hi[0] - lo[0]), 0.5 * (hi[1] - lo[1]), 0.5 * (hi[2] - lo[2])];
  function viewOblique() {
    controls.target.set(0, 0, 0);
    const dist = 0.6 * fitDistance(Math.hypot(half[0], half[1]), Math.hypot(half[0], half[1]) * 0.75);
    const dir = new THREE.Vector3(-0.35, -0.8, 0.75).normalize();
    camera.position.copy(dir.multiplyScalar(dist));
    camera.up.set(0, 0, 1);
    placeCamera();
  }
  function viewTop() {
    controls.target.set(0, 0, 0);
    const h = half[2] + 1.08 * fitDistance(half[0], half[1]);
    camera.position.set(0, -1e-4 * h, h);
    camera.up.set(0, 0, 1);
    placeCamera();
  }
  // From above the sensors, their regions filling the view.
  function viewSensors() {
    if (!sensors.length) return viewOblique();
    const box = new THREE.Box3();
    for (const s of sensors) box.expandByObject(s.item);
    const c = box.getCenter(new THREE.Vector3()), size = box.getSize(new THREE.Vector3());
    controls.target.copy(c);
    const dist = 1.15 * fitDistance(0.5 * size.x, 0.5 * size.y);
    camera.position.set(c.x - 0.3 * dist, c.y - 0.7 * dist, c.z + 0.75 * dist);
    camera.up.set(0, 0, 1);
    placeCamera();
  }
  // From just behind and above sensor i, along its boresight: its region and what it sees.
  function viewSensor(i) {
    const s = sensors[i];
    const r = Math.max(1, s.reach);
    camera.position.copy(s.position).addScaledVector(s.boresight, -0.3 * r).add(new THREE.Vector3(0, 0, 0.15 * r));
    controls.target.copy(s.position).addScaledVector(s.boresight, 0.35 * r);
    camera.up.set(0, 0, 1);
    placeCamera();
  }

  // ---- Panels ----
  const summary = document.getElementById('summary');
  const simplified = meta.merged_points > 0
    ? `Drawn: ${meta.triangles_drawn.toLocaleString('en')} triangles (budget ${meta.triangle_budget.toLocaleString('en')}): ` +
      `${meta.merged_points.toLocaleString('en')} task points of uncovered flat ground, one reason each, ` +
      `drawn as ${meta.merged_triangles.toLocaleString('en')} triangles of merged rectangles (same colours; a click there gives the reason only).`
    : `Drawn: every task point (${meta.triangles_drawn.toLocaleString('en')} triangles` +
      (meta.triangles_drawn > meta.triangle_budget
        ? `, above the budget of ${meta.triangle_budget.toLocaleString('en')}: no uncovered flat ground to merge).`
        : ').');
  const whileMoving = motion
    ? `While the view moves: a reduced model of ${d.moving.source.length.toLocaleString('en')} triangles ` +
      `(budget ${meta.moving_budget.toLocaleString('en')}; corners merged in ${formatG(meta.moving_cell, 3)} m cubes, ` +
      'each triangle in the colour of one it stands for); at rest, the whole surface.'
    : '';
  summary.append(
    el('h1', {}, meta.title || 'flashcov'),
    el('table', {},
      el('tr', {}, el('th', {}, 'H'), el('td', {}, `${formatG(report.H, 6)} m² (normalized ${formatG(report.H_normalized, 3)})`)),
      el('tr', {}, el('th', {}, 'covered'), el('td', {}, `${percent(report.covered_area, report.total_area)} · ${area(report.covered_area)} of ${area(report.total_area)}`)),
      el('tr', {}, el('th', {}, 'task points'), el('td', {}, report.task_points.toLocaleString('en'))),
      el('tr', {}, el('th', {}, 'sensors'), el('td', {}, String(report.sensors.length)))),
    el('p', {class: 'note', id: 'simplified'}, simplified),
    ...(motion ? [el('p', {class: 'note', id: 'moving'}, whileMoving)] : []));

  const fieldBox = document.getElementById('fields');
  const buttons = {};
  for (const [name, label] of FIELDS) {
    buttons[name] = el('button', {onclick: () => setField(name), 'data-field': name}, label);
    fieldBox.append(buttons[name]);
  }
  const legend = document.getElementById('legend');

  function legendBar(ramp, heading) {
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
  const total = report.total_area;
  const notCovered = total - report.covered_area;
  function fillLegend() {
    legend.replaceChildren();
    const c = meta.colours;
    const reasons = meta.reasons;
    if (field === 'overview') {
      legend.append(...legendBar(c.overview_ramp, `covered ${percent(report.covered_area, total)}: C = exp(−μ d_s)`));
      for (let r = 1; r < reasons.length; ++r)
        legend.append(entry(c.muted_reason[r], `not covered: ${reasons[r]}  ${percent(report.area_by_reason[reasons[r]], total)}`));
    } else if (field === 'coverage') {
      legend.append(...legendBar(c.coverage_ramp, 'coverage C of covered points'));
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

  function setField(name) {
    if (!FIELDS.some(([f]) => f === name)) throw new Error('unknown field ' + name + ': one of ' + FIELDS.map(([f]) => f).join(', '));
    field = name;
    for (const [f] of FIELDS) buttons[f].classList.toggle('on', f === name);
    paintAll();
    fillLegend();
    render();
  }

  // Sensors
  const sensorList = document.getElementById('sensor-list');
  const checks = [];
  function setSensorVisible(i, on) {
    if (!(i >= 0 && i < sensors.length)) throw new Error('no sensor ' + i);
    sensors[i].item.visible = !!on;
    checks[i].checked = !!on;
    allBox.checked = sensors.every((s) => s.item.visible);
    render();
  }
  const allBox = el('input', {type: 'checkbox', id: 'sensor-all'});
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
      el('button', {class: 'small', onclick: () => viewSensor(i), title: 'view from this sensor'}, 'view')));
  });
  document.getElementById('view-top').addEventListener('click', viewTop);
  document.getElementById('view-3d').addEventListener('click', viewOblique);
  document.getElementById('view-sensors').addEventListener('click', viewSensors);

  // ---- Picking ----
  const pos = surface.geometry.getAttribute('position').array;
  const ndc = new THREE.Vector2();
  const raycaster = new THREE.Raycaster();
  // The drawn triangle nearest along the ray (Möller–Trumbore over every triangle), or -1.
  function hitTriangle(x, y) {
    const rect = canvas.getBoundingClientRect();
    ndc.set(((x - rect.left) / rect.width) * 2 - 1, -((y - rect.top) / rect.height) * 2 + 1);
    raycaster.setFromCamera(ndc, camera);
    const o = raycaster.ray.origin, dir = raycaster.ray.direction;
    const ox = o.x, oy = o.y, oz = o.z, dx = dir.x, dy = dir.y, dz = dir.z;
    let best = -1, bestT = Infinity;
    for (let i = 0, n = d.drawn; i < n; ++i) {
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
  function drawnOf(taskPoint) {
    if (!d.point) return taskPoint < d.drawn ? taskPoint : -1;
    let a = 0, b = d.drawn - meta.merged_triangles;
    while (a < b) {
      const m = (a + b) >> 1;
      if (d.point[m] < taskPoint) a = m + 1;
      else b = m;
    }
    return a < d.drawn && d.point[a] === taskPoint ? a : -1;
  }
  // Task point values of drawn triangle i as the per-point CSV writes them.
  function valuesOf(i) {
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
  function centroidLocal(i) {
    const v = d.vertices, tri = d.triangles;
    return [0, 1, 2].map((k) => (v[3 * tri[3 * i] + k] + v[3 * tri[3 * i + 1] + k] + v[3 * tri[3 * i + 2] + k]) / 3 - centre[k]);
  }
  function screenPosition(taskPoint) {
    const i = drawnOf(taskPoint);
    if (i < 0) return null;
    const p = new THREE.Vector3(...centroidLocal(i)).project(camera);
    const rect = canvas.getBoundingClientRect();
    return [rect.left + ((p.x + 1) / 2) * rect.width, rect.top + ((1 - p.y) / 2) * rect.height];
  }
  const pickBox = document.getElementById('pick');
  const marker = pointMarker(0xff00ff, 11, true);
  marker.visible = false;
  marker.renderOrder = 1;
  scene.add(marker);
  function pick(x, y) {
    const i = hitTriangle(x, y);
    pickBox.replaceChildren();
    if (i < 0) {
      marker.visible = false;
      pickBox.append(el('div', {class: 'note'}, 'no surface under the pointer'));
      render();
      return null;
    }
    const r = valuesOf(i);
    marker.position.set(...centroidLocal(i));
    marker.visible = true;
    const rows = r.merged
      ? [['task point', 'merged ground'], ['k', r.k], ['reason', r.reason]]
      : [['task point', r.task_point], ['position', r.position.join(', ')], ['coverage', r.coverage],
        ['k', r.k], ['best sensor', r.best_sensor], ['reason', r.reason]];
    const table = el('table', {});
    for (const [k, v] of rows) table.append(el('tr', {}, el('th', {}, k), el('td', {'data-key': k.replace(' ', '_')}, v)));
    pickBox.append(table);
    if (r.merged) pickBox.append(el('div', {class: 'note'}, 'uncovered flat ground merged for drawing: the per-point CSV has each point'));
    render();
    return r;
  }
  let down = null;
  canvas.addEventListener('pointerdown', (e) => (down = [e.clientX, e.clientY]));
  canvas.addEventListener('pointerup', (e) => {
    if (down && Math.hypot(e.clientX - down[0], e.clientY - down[1]) < 4) pick(e.clientX, e.clientY);
    down = null;
  });

  // Frames per second while the camera turns about the target for `seconds` (measurement):
  // frames of the reduced model, as while a person turns the view, or with `whole` of the
  // whole surface. The camera then returns to where it was, and the whole surface is drawn.
  function orbit(seconds = 3, whole = false) {
    const from = camera.position.clone();
    return new Promise((resolve) => {
      const start = performance.now();
      let frames = 0;
      const step = () => {
        const now = performance.now();
        if (now - start >= seconds * 1000) {
          camera.position.copy(from);
          camera.lookAt(controls.target);
          render();
          resolve((frames * 1000) / (now - start));
          return;
        }
        const a = 0.02;
        const off = camera.position.clone().sub(controls.target);
        off.applyAxisAngle(new THREE.Vector3(0, 0, 1), a);
        camera.position.copy(controls.target).add(off);
        camera.lookAt(controls.target);
        render(!whole);
        ++frames;
        requestAnimationFrame(step);
      };
      requestAnimationFrame(step);
    });
  }

  window.addEventListener('resize', resize);
  setField('overview');
  resize();
  viewOblique();
  const tBuilt = performance.now();
  started = true;
  render();
  const tRendered = performance.now();
  // The values pick shows for a task point, wherever it is on the screen (null when merged).
  function values(taskPoint) {
    const i = drawnOf(taskPoint);
    return i < 0 ? null : valuesOf(i);
  }
  // A frame of the current view: the reduced model when `moving` (where there is one).
  function drawFrame(moving) {
    clearTimeout(restTimer);
    render(!!moving);
  }
  window.flashcovViewer = {setField, setSensorVisible, screenPosition, pick, values, orbit, drawFrame,
    lastFrame: () => lastFrame, frameCount: () => ({...frameCount}), viewTop, viewOblique, viewSensors, viewSensor, timings: null};
  requestAnimationFrame(() => {
    const b = document.body;
    b.dataset.triangles = String(meta.task_points);
    b.dataset.trianglesDrawn = String(d.drawn);
    b.dataset.trianglesMoving = String(motion ? d.moving.source.length : d.drawn);
    b.dataset.sensors = String(meta.sensors.length);
    window.flashcovViewer.timings = {
      data_parsed_ms: t0, decode_ms: tDecoded - t0, build_ms: tBuilt - tDecoded, render_ms: tRendered - tBuilt,
      first_frame_ms: performance.now(),
    };
    b.dataset.ready = '1';
  });
}

main().catch((e) => {
  const box = document.getElementById('error');
  box.textContent = 'flashcov viewer: ' + e.message;
  box.style.display = 'block';
  console.error(e);
});
