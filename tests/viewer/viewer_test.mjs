// The viewer in a real browser (tests/README.md, "Viewer"): runs `flashcov evaluate` on a scene
// with the outputs report and viewer and the per-point CSV, opens viewer.html from file:// in
// Debian's Chromium (headless, SwiftShader WebGL) through playwright-core, and checks the
// page against the CSV the same run wrote.
//
//   node viewer_test.mjs --flashcov BIN --scene SCENE --out DIR [--shots DIR] [--measure]
//
// Exit 0: passed; 1: failed; 77: skipped (no Chromium or no playwright-core: ctest's
// SKIP_RETURN_CODE). --measure only opens the page and prints the time to first frame, the
// page's size and the frames per second while orbiting (no checks).
import {execFileSync} from 'node:child_process';
import {existsSync, mkdirSync, readFileSync, rmSync, statSync} from 'node:fs';
import {createRequire} from 'node:module';
import {dirname, join, resolve} from 'node:path';
import {fileURLToPath, pathToFileURL} from 'node:url';

const SKIP = 77;
const here = dirname(fileURLToPath(import.meta.url));
const args = {};
for (let i = 2; i < process.argv.length; ++i) {
  const a = process.argv[i];
  if (a === '--measure') args.measure = true;
  else args[a.replace(/^--/, '')] = process.argv[++i];
}
for (const k of ['flashcov', 'scene', 'out'])
  if (!args[k]) {
    console.error(`usage: node viewer_test.mjs --flashcov BIN --scene SCENE --out DIR [--shots DIR] [--measure]`);
    process.exit(2);
  }
const chromiumPath = process.env.FLASHCOV_CHROMIUM || '/usr/bin/chromium';
if (!existsSync(chromiumPath)) {
  console.log(`SKIP: no Chromium at ${chromiumPath}`);
  process.exit(SKIP);
}
let chromium;
try {
  const require = createRequire(join(here, '../../apps/viewer/package.json'));
  ({chromium} = require('playwright-core'));
} catch (e) {
  console.log('SKIP: playwright-core is not installed (npm ci in apps/viewer): ' + e.message);
  process.exit(SKIP);
}

const failures = [];
function check(ok, what) {
  if (!ok) failures.push(what);
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}`);
}

// ---- The run ----
const out = resolve(args.out);
rmSync(out, {recursive: true, force: true});
mkdirSync(out, {recursive: true});
const csvPath = join(out, 'points.csv');
const tRun = Date.now();
execFileSync(args.flashcov, ['evaluate', args.scene, '--out', join(out, 'run'), '--outputs', 'report,viewer',
  ...(args.measure ? [] : ['--per-point', csvPath]), '--quiet'], {stdio: 'inherit'});
const runSeconds = (Date.now() - tRun) / 1000;
const runDir = join(out, 'run');
const report = JSON.parse(readFileSync(join(runDir, 'report.json'), 'utf8'));
const pageBytes = statSync(join(runDir, 'viewer.html')).size;
const dataBytes = statSync(join(runDir, 'viewer_data.js')).size;

// ---- The browser ----
const browser = await chromium.launch({
  executablePath: chromiumPath,
  headless: true,
  args: ['--headless', '--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
});
const errors = [];
try {
  const page = await browser.newPage({viewport: {width: 800, height: 600}});
  await page.addInitScript(inPage);
  page.on('console', (m) => {
    if (m.type() === 'error') errors.push(m.text());
  });
  page.on('pageerror', (e) => errors.push(String(e)));
  // The data script of a city is hundreds of MB: the first frame, not the load event, is waited
  // for.
  await page.goto(pathToFileURL(join(runDir, 'viewer.html')).href, {waitUntil: 'commit'});
  await page.waitForSelector('body[data-ready="1"]', {timeout: args.measure ? 600000 : 100000});
  const timings = await page.evaluate(() => window.flashcovViewer.timings);
  const body = await page.evaluate(() => ({...document.body.dataset}));
  const shots = args.shots ? resolve(args.shots) : null;
  if (shots) mkdirSync(shots, {recursive: true});
  const name = args.scene.replace(/.*\//, '').replace(/\.yaml$/, '');
  const shot = async (suffix) => {
    if (shots) await page.screenshot({path: join(shots, `${name}_${suffix}.png`)});
  };
  await shot('overview');
  console.log(`page: viewer.html ${pageBytes} B, viewer_data.js ${dataBytes} B; ` +
    `first frame ${timings.first_frame_ms.toFixed(0)} ms (data parsed ${timings.data_parsed_ms.toFixed(0)}, ` +
    `decode ${timings.decode_ms.toFixed(0)}, build ${timings.build_ms.toFixed(0)}, render ` +
    `${timings.render_ms.toFixed(0)}); flashcov evaluate ${runSeconds.toFixed(1)} s; ` +
    `task points ${body.triangles}, drawn ${body.trianglesDrawn}, sensors ${body.sensors}`);
  if (args.measure) {
    const fps = await page.evaluate(() => window.flashcovViewer.orbit(5));
    const wholeFps = await page.evaluate(() => window.flashcovViewer.orbit(5, true));
    const pickMs = await page.evaluate(() => {
      const t = performance.now();
      window.flashcovViewer.pick(400, 300);
      return performance.now() - t;
    });
    await page.evaluate(() => window.flashcovViewer.drawFrame(true));
    await shot('moving');
    await page.evaluate(() => window.flashcovViewer.drawFrame(false));
    console.log(`orbit: ${fps.toFixed(1)} frames per second moving (${body.trianglesMoving} triangles), ` +
      `${wholeFps.toFixed(1)} drawing the whole surface; a pick at the centre ${pickMs.toFixed(0)} ms`);
    await page.evaluate(() => window.flashcovViewer.viewTop());
    await shot('top');
    await page.evaluate(() => window.flashcovViewer.viewSensors());
    await shot('sensors');
    await page.evaluate(() => window.flashcovViewer.drawFrame(true));
    await shot('sensors_moving');
    await page.evaluate(() => window.flashcovViewer.drawFrame(false));
    await page.evaluate(() => window.flashcovViewer.setField('k'));
    await shot('sensors_k');
    check(errors.length === 0, 'no console error: ' + errors.join(' | '));
    process.exitCode = failures.length ? 1 : 0;
  } else {
    await runChecks(page, report, body, shot);
  }
} finally {
  await browser.close();
}

// The canvas's pixels (the WebGL canvas keeps its drawing buffer), kept in the page under
// `name`, and what the checks read of them, computed there.
function inPage() {
  const snaps = {};
  window.flashcovTest = {
    snap(name) {
      const c = document.getElementById('view');
      const t = document.createElement('canvas');
      t.width = c.width, t.height = c.height;
      const g = t.getContext('2d');
      g.drawImage(c, 0, 0);
      snaps[name] = g.getImageData(0, 0, t.width, t.height).data;
    },
    // Pixels off the white background, and those of them with colour (channels apart by 16+).
    surface(name) {
      const p = snaps[name];
      let surface = 0, coloured = 0;
      for (let i = 0; i < p.length; i += 4) {
        const r = p[i], g = p[i + 1], b = p[i + 2];
        if (r === 255 && g === 255 && b === 255) continue;
        ++surface;
        if (Math.max(r, g, b) - Math.min(r, g, b) >= 16) ++coloured;
      }
      return {surface: surface / (p.length / 4), coloured: coloured / (p.length / 4)};
    },
    // Pixels that differ between two snaps, and how many of them were `colour` (± 12 in all) in a.
    diff(a, b, colour) {
      const p = snaps[a], q = snaps[b];
      let changed = 0, ofColour = 0;
      for (let i = 0; i < p.length; i += 4) {
        if (p[i] === q[i] && p[i + 1] === q[i + 1] && p[i + 2] === q[i + 2]) continue;
        ++changed;
        if (colour && Math.abs(p[i] - colour[0]) + Math.abs(p[i + 1] - colour[1]) + Math.abs(p[i + 2] - colour[2]) <= 12)
          ++ofColour;
      }
      return {changed, fraction: changed / (p.length / 4), ofColour};
    },
  };
}
function snap(page, name) {
  return page.evaluate((n) => window.flashcovTest.snap(n), name);
}
function diff(page, a, b, colour = null) {
  return page.evaluate(([x, y, c]) => window.flashcovTest.diff(x, y, c), [a, b, colour]);
}

function parseCsv(text) {
  const lines = text.trim().split('\n');
  const head = lines[0].split(',');
  return lines.slice(1).map((l) => {
    const f = l.split(',');  // the per-point CSV has no quoted fields
    const row = {};
    head.forEach((h, i) => (row[h] = f[i]));
    return row;
  });
}

async function runChecks(page, report, body, shot) {
  const rows = parseCsv(readFileSync(csvPath, 'utf8'));
  check(body.ready === '1', 'data-ready="1"');
  check(Number(body.triangles) === report.task_points && rows.length === report.task_points,
    `data-triangles ${body.triangles} = report.json task_points ${report.task_points} = CSV rows ${rows.length}`);
  check(Number(body.trianglesDrawn) === report.task_points, `data-triangles-drawn ${body.trianglesDrawn} (nothing merged)`);
  check(Number(body.sensors) === report.sensors.length, `data-sensors ${body.sensors} = ${report.sensors.length}`);

  // Colour: the first frame (the overview, the default 3D view).
  await snap(page, 'first');
  const {surface, coloured} = await page.evaluate(() => window.flashcovTest.surface('first'));
  check(surface >= 0.2 && coloured > 0.005,
    `the surface in its colours over ${(100 * surface).toFixed(1)} % of the canvas (>= 20 %), ` +
    `${(100 * coloured).toFixed(1)} % with chroma`);

  // Switching the field changes the picture, and switching back restores it.
  // Each field differs from the overview and from the field before it.
  let previous = 'first';
  for (const f of ['coverage', 'k', 'best_sensor', 'reason']) {
    await page.evaluate((x) => window.flashcovViewer.setField(x), f);
    await snap(page, f);
    const fromOverview = (await diff(page, 'first', f)).fraction;
    const fromPrevious = (await diff(page, previous, f)).fraction;
    check(fromOverview > 0.01 && fromPrevious > 0.001,
      `field ${f} changes ${(100 * fromOverview).toFixed(1)} % of the overview's pixels, ` +
      `${(100 * fromPrevious).toFixed(2)} % of ${previous === 'first' ? 'the overview' : previous}'s`);
    await shot(f);
    previous = f;
  }
  await page.evaluate(() => window.flashcovViewer.setField('overview'));
  await snap(page, 'back');
  check((await diff(page, 'first', 'back')).changed === 0, 'back to overview: the same pixels');

  // While the view moves, the reduced model: coloured, not the whole surface's pixels, and the
  // whole surface's again once drawn at rest. A real drag draws it, and the whole surface
  // returns once the view has rested.
  const meta = await page.evaluate(() => window.flashcovViewerData.meta);
  const moving = Number(body.trianglesMoving);
  check(moving === meta.triangles_moving && moving > 0 && moving <= meta.moving_budget &&
    moving < Number(body.trianglesDrawn),
  `data-triangles-moving ${moving}: the reduced model within its budget of ${meta.moving_budget} ` +
    `(${meta.moving_kept} triangles as they are, the rest clustered in ${meta.moving_cell.toFixed(2)} m cubes)`);
  await page.evaluate(() => window.flashcovViewer.drawFrame(true));
  await snap(page, 'moving');
  await shot('moving');
  const movingSurface = await page.evaluate(() => window.flashcovTest.surface('moving'));
  const fromWhole = (await diff(page, 'first', 'moving')).fraction;
  check(movingSurface.surface >= 0.2 && fromWhole > 0,
    `a moving frame: surface over ${(100 * movingSurface.surface).toFixed(1)} % of the canvas, ` +
    `${(100 * fromWhole).toFixed(1)} % of the pixels not the whole surface's`);
  await page.evaluate(() => window.flashcovViewer.drawFrame(false));
  await snap(page, 'rest');
  check((await diff(page, 'first', 'rest')).changed === 0, 'at rest: the whole surface, the same pixels');
  const before = await page.evaluate(() => window.flashcovViewer.frameCount());
  await page.mouse.move(400, 300);
  await page.mouse.down();
  await page.mouse.move(440, 310, {steps: 4});
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(r)));
  const during = await page.evaluate(() => window.flashcovViewer.frameCount());
  await page.mouse.up();
  // The frame at rest comes REST_MS after the last change, once the moving frames are drawn
  // (seconds on a loaded machine): waited for, up to 20 s.
  await page.waitForFunction((whole) => window.flashcovViewer.frameCount().whole > whole, during.whole,
    {timeout: 20000}).catch(() => {});
  const after = await page.evaluate(() => window.flashcovViewer.frameCount());
  const last = await page.evaluate(() => window.flashcovViewer.lastFrame());
  check(during.moving > before.moving && after.whole > during.whole && last === 'whole',
    `a drag draws ${during.moving - before.moving} frame(s) of the reduced model, the view at rest ` +
    `${after.whole - during.whole} of the whole surface, the last`);

  // Hiding a sensor removes its wireframe (and marker): the pixels that change had its colour.
  const colour = await page.evaluate(() => window.flashcovViewerData.meta.colours.sensor[0]);
  await page.evaluate(() => window.flashcovViewer.viewTop());
  await shot('top');
  await snap(page, 'shown');
  await page.evaluate(() => window.flashcovViewer.setSensorVisible(0, false));
  await snap(page, 'hidden');
  const {changed, ofColour} = await diff(page, 'shown', 'hidden', colour);
  check(changed > 50 && ofColour >= 0.8 * changed,
    `hiding sensor 0 changes ${changed} pixels, ${ofColour} of them in its colour`);
  const checkbox = await page.$('input[data-sensor="0"]');
  check(!(await checkbox.isChecked()), 'its toggle shows it hidden');
  await checkbox.click();
  await snap(page, 'again');
  check((await diff(page, 'shown', 'again')).changed === 0, 'its toggle shows it again: the same pixels');

  // The values of every 16th task point and of every covered one as the CSV has them.
  const sample = rows.filter((r, i) => i % 16 === 0 || Number(r.k) > 0);
  const mismatch = await page.evaluate((csvRows) => {
    const bad = [];
    for (const r of csvRows) {
      const v = window.flashcovViewer.values(Number(r.index));
      const want = [r.index, r.cx, r.cy, r.cz, r.coverage, r.k, r.best_sensor, r.reason].join(',');
      const got = v && [v.task_point, ...v.position, v.coverage, v.k, v.best_sensor, v.reason].join(',');
      if (got !== want && bad.length < 5) bad.push(`${want} != ${got}`);
    }
    return bad;
  }, sample.map(({index, cx, cy, cz, coverage, k, best_sensor, reason}) => ({index, cx, cy, cz, coverage, k, best_sensor, reason})));
  check(mismatch.length === 0, `${sample.length} task points' values equal their CSV rows ${mismatch.join('; ')}`);

  // A click at a known task point shows its CSV values: the largest covered points, from the
  // top, the first whose centroid's pixel shows it (not hidden under another surface).
  await page.evaluate(() => window.flashcovViewer.viewTop());
  const byIndex = new Map(rows.map((r) => [r.index, r]));
  const candidates = rows.filter((r) => Number(r.k) > 0)
    .sort((a, b) => Number(b.area) - Number(a.area)).map((r) => Number(r.index));
  // In the page: the first candidate whose screen position is clear of the panels and shows it.
  const found = await page.evaluate((list) => {
    for (const t of list) {
      const p = window.flashcovViewer.screenPosition(t);
      if (!p || p[0] < 300 || p[0] > 500 || p[1] < 200 || p[1] > 400) continue;
      const got = window.flashcovViewer.pick(p[0], p[1]);
      if (got && got.task_point === String(t)) return {p, got};
    }
    return null;
  }, candidates);
  let clicked = null;
  if (found) {
    await page.mouse.click(found.p[0], found.p[1]);
    const panel = await page.$$eval('#pick td', (tds) => Object.fromEntries(tds.map((t) => [t.dataset.key, t.textContent])));
    clicked = {r: byIndex.get(found.got.task_point), got: found.got, panel};
  }
  check(clicked !== null, 'a covered task point is found under its own screen position');
  if (clicked) {
    const {r, got, panel} = clicked;
    await shot('pick');
    const want = {task_point: r.index, position: `${r.cx}, ${r.cy}, ${r.cz}`, coverage: r.coverage, k: r.k,
      best_sensor: r.best_sensor, reason: r.reason};
    const fromPick = {task_point: got.task_point, position: got.position.join(', '), coverage: got.coverage, k: got.k,
      best_sensor: got.best_sensor, reason: got.reason};
    check(JSON.stringify(fromPick) === JSON.stringify(want),
      `pick at task point ${r.index}: ${JSON.stringify(fromPick)} = CSV ${JSON.stringify(want)}`);
    check(JSON.stringify(panel) === JSON.stringify(want), `the pick panel after a click: ${JSON.stringify(panel)}`);
  }
  check(errors.length === 0, 'no console error' + (errors.length ? ': ' + errors.join(' | ') : ''));
  process.exitCode = failures.length ? 1 : 0;
  if (failures.length) console.log(`${failures.length} check(s) failed`);
}
