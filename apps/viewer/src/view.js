// The 3D view: renderer, camera and orbit controls, the surface (and the reduced model drawn
// while the camera moves), the sensors, frames on demand and the preset views.
import * as THREE from 'three';
import {OrbitControls} from 'three/addons/controls/OrbitControls.js';

import {buildSensors, buildSurface, paint, radiusOf} from './surface.js';

// After the last change of the view, the whole surface is drawn again once it has rested
// this long (ms).
const REST_MS = 250;

export class View {
  constructor(d, canvas) {
    this.d = d;
    this.canvas = canvas;
    const lo = d.meta.bounds_min, hi = d.meta.bounds_max;
    this.centre = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2])];
    this.half = [0.5 * (hi[0] - lo[0]), 0.5 * (hi[1] - lo[1]), 0.5 * (hi[2] - lo[2])];
    const radius = radiusOf(d);

    const renderer = new THREE.WebGLRenderer({canvas, antialias: false, preserveDrawingBuffer: true});
    renderer.setPixelRatio(window.devicePixelRatio || 1);
    renderer.setClearColor(0xffffff, 1);
    this.renderer = renderer;
    this.scene = new THREE.Scene();
    this.camera = new THREE.PerspectiveCamera(45, 1, radius * 1e-4, radius * 20);
    this.camera.up.set(0, 0, 1);
    this.controls = new OrbitControls(this.camera, canvas);
    this.controls.enableDamping = false;
    this.controls.screenSpacePanning = true;

    this.surface = buildSurface(d.vertices, d.triangles, this.centre);
    this.scene.add(this.surface);
    // While the view changes, the reduced model stands in for the surface.
    this.motion = d.moving ? buildSurface(d.moving.vertices, d.moving.triangles, this.centre) : null;
    if (this.motion) {
      this.motion.material = this.surface.material;
      this.motion.visible = false;
      this.scene.add(this.motion);
    }
    const {group, sensors} = buildSensors(d, this.centre);
    this.scene.add(group);
    this.sensors = sensors;

    this.pending = false;
    this.started = false;  // no frame before the page is set up: one first frame
    this.restTimer = 0;
    this.lastFrame = '';  // what the last frame drew: 'moving' (the reduced model) or 'whole'
    this.frameCount = {moving: 0, whole: 0};
    this.placing = false;
    this.controls.addEventListener('change', () => {
      if (!this.placing) this.requestRender();
    });
  }

  // Colours both surfaces by `field`.
  paint(field) {
    paint(this.surface, this.d, field);
    if (this.motion) paint(this.motion, this.d, field, this.d.moving.source);
  }

  resize() {
    const w = window.innerWidth, h = window.innerHeight;
    this.renderer.setSize(w, h, false);
    this.canvas.style.width = w + 'px';
    this.canvas.style.height = h + 'px';
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.render();
  }

  // A frame: of the whole surface, or with `moving` of the reduced model where there is one.
  render(moving = false) {
    if (!this.started) return;
    const reduced = moving && this.motion !== null;
    this.lastFrame = reduced ? 'moving' : 'whole';
    ++this.frameCount[this.lastFrame];
    this.surface.visible = !reduced;
    if (this.motion) this.motion.visible = reduced;
    const camera = this.camera;
    camera.updateMatrixWorld();  // the view's own matrix for the light, not the last frame's
    this.surface.material.uniforms.upView.value.set(0, 0, 1).transformDirection(camera.matrixWorldInverse);
    this.renderer.render(this.scene, camera);
  }

  // The view changed (orbit, pan, zoom): a frame of the reduced model on the next animation
  // frame, and one of the whole surface once the view has rested for REST_MS.
  requestRender() {
    if (this.motion) {
      clearTimeout(this.restTimer);
      this.restTimer = setTimeout(() => this.render(false), REST_MS);
    }
    if (this.pending) return;
    this.pending = true;
    requestAnimationFrame(() => {
      this.pending = false;
      this.render(true);
    });
  }

  // A frame of the current view: the reduced model when `moving` (where there is one).
  drawFrame(moving) {
    clearTimeout(this.restTimer);
    this.render(!!moving);
  }

  // A view set from the page (the view buttons, the test hooks): a frame of the whole surface.
  placeCamera() {
    this.placing = true;
    this.controls.update();
    this.placing = false;
    clearTimeout(this.restTimer);
    this.render();
  }

  // The distance at which the box of half-sizes (hx, hy) fills the view (vertical fov, aspect).
  fitDistance(hx, hy) {
    const t = Math.tan((this.camera.fov * Math.PI) / 360);
    return Math.max(hy / t, hx / (t * this.camera.aspect));
  }

  viewOblique() {
    const half = this.half;
    this.controls.target.set(0, 0, 0);
    const dist = 0.6 * this.fitDistance(Math.hypot(half[0], half[1]), Math.hypot(half[0], half[1]) * 0.75);
    const dir = new THREE.Vector3(-0.35, -0.8, 0.75).normalize();
    this.camera.position.copy(dir.multiplyScalar(dist));
    this.camera.up.set(0, 0, 1);
    this.placeCamera();
  }

  viewTop() {
    const half = this.half;
    this.controls.target.set(0, 0, 0);
    const h = half[2] + 1.08 * this.fitDistance(half[0], half[1]);
    this.camera.position.set(0, -1e-4 * h, h);
    this.camera.up.set(0, 0, 1);
    this.placeCamera();
  }

  // From above the sensors, their regions filling the view.
  viewSensors() {
    if (!this.sensors.length) return this.viewOblique();
    const box = new THREE.Box3();
    for (const s of this.sensors) box.expandByObject(s.item);
    const c = box.getCenter(new THREE.Vector3()), size = box.getSize(new THREE.Vector3());
    this.controls.target.copy(c);
    const dist = 1.15 * this.fitDistance(0.5 * size.x, 0.5 * size.y);
    this.camera.position.set(c.x - 0.3 * dist, c.y - 0.7 * dist, c.z + 0.75 * dist);
    this.camera.up.set(0, 0, 1);
    this.placeCamera();
  }

  // From just behind and above sensor i, along its boresight: its region and what it sees.
  viewSensor(i) {
    const s = this.sensors[i];
    const r = Math.max(1, s.reach);
    this.camera.position.copy(s.position).addScaledVector(s.boresight, -0.3 * r).add(new THREE.Vector3(0, 0, 0.15 * r));
    this.controls.target.copy(s.position).addScaledVector(s.boresight, 0.35 * r);
    this.camera.up.set(0, 0, 1);
    this.placeCamera();
  }

  // Frames per second while the camera turns about the target for `seconds` (measurement):
  // frames of the reduced model, as while a person turns the view, or with `whole` of the
  // whole surface. The camera then returns to where it was, and the whole surface is drawn.
  orbit(seconds = 3, whole = false) {
    const camera = this.camera, target = this.controls.target;
    const from = camera.position.clone();
    return new Promise((resolve) => {
      const start = performance.now();
      let frames = 0;
      const step = () => {
        const now = performance.now();
        if (now - start >= seconds * 1000) {
          camera.position.copy(from);
          camera.lookAt(target);
          this.render();
          resolve((frames * 1000) / (now - start));
          return;
        }
        const a = 0.02;
        const off = camera.position.clone().sub(target);
        off.applyAxisAngle(new THREE.Vector3(0, 0, 1), a);
        camera.position.copy(target).add(off);
        camera.lookAt(target);
        this.render(!whole);
        ++frames;
        requestAnimationFrame(step);
      };
      requestAnimationFrame(step);
    });
  }
}
