// The page of flashcov's `viewer` output (apps/viewer/README.md): the task-point surface coloured
// by a field, the sensors with their sensing regions D_E, a summary from report.json and the
// values of a clicked point as the per-point CSV writes them. Reads window.flashcovViewerData
// (viewer_data.js, loaded before this script).
import {load} from './data.js';
import {fillSummary, makeFieldPanel, makeSensorPanel} from './panels.js';
import {Picker} from './pick.js';
import {View} from './view.js';

const t0 = performance.now();

async function main() {
  const d = await load();
  const meta = d.meta;
  const tDecoded = performance.now();
  const view = new View(d, document.getElementById('view'));
  fillSummary(d);
  const setField = makeFieldPanel(d, view);
  const setSensorVisible = makeSensorPanel(d, view);
  const picker = new Picker(d, view);

  window.addEventListener('resize', () => view.resize());
  setField('overview');
  view.resize();
  view.viewOblique();
  const tBuilt = performance.now();
  view.started = true;
  view.render();
  const tRendered = performance.now();
  // The test hooks (apps/README.md, "viewer.html and viewer_data.js").
  window.flashcovViewer = {
    setField,
    setSensorVisible,
    screenPosition: (taskPoint) => picker.screenPosition(taskPoint),
    pick: (x, y) => picker.pick(x, y),
    values: (taskPoint) => picker.values(taskPoint),
    orbit: (seconds, whole) => view.orbit(seconds, whole),
    drawFrame: (moving) => view.drawFrame(moving),
    lastFrame: () => view.lastFrame,
    frameCount: () => ({...view.frameCount}),
    viewTop: () => view.viewTop(),
    viewOblique: () => view.viewOblique(),
    viewSensors: () => view.viewSensors(),
    viewSensor: (i) => view.viewSensor(i),
    timings: null,
  };
  requestAnimationFrame(() => {
    const b = document.body;
    b.dataset.triangles = String(meta.task_points);
    b.dataset.trianglesDrawn = String(d.drawn);
    b.dataset.trianglesMoving = String(d.moving ? d.moving.source.length : d.drawn);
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
