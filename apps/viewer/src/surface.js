// The drawn surface and the sensors as three.js objects: colours of a field (the palettes and
// ramps viewer_data.js carries, engine/base/palette.h), the surface meshes, the sensors'
// markers, boresight arrows and D_E wireframes.
import * as THREE from 'three';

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
export function buildSurface(v, tri, centre) {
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
export function paint(mesh, d, field, source = null) {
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

export function buildSensors(d, centre) {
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
export function pointMarker(colour, px, onTop = false) {
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.BufferAttribute(new Float32Array(3), 3));
  return new THREE.Points(g, new THREE.PointsMaterial({color: colour, size: px, sizeAttenuation: false, depthTest: !onTop}));
}

export function radiusOf(d) {
  const lo = d.meta.bounds_min, hi = d.meta.bounds_max;
  return 0.5 * Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]) || 1;
}
