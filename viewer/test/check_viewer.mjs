// Drives a viewer page in headless Chromium (playwright-core, the system's /usr/bin/chromium) as a
// user would, and records what it saw; tests/test_viewer.cpp runs it and compares the screenshots
// with the frames spheremorph rendered through OSMesa.
//
//   node check_viewer.mjs --page PAGE.html --out DIR [--files A.glb B.glb ...] [--chromium PATH]
//
// With --files the page is the standalone viewer and the files are opened through its file
// picker. Checks (each a line "ok ..." or "FAIL ..."; exit 1 when one fails):
//   - the page loads from file:// and becomes ready with no console error, no page error and no
//     request other than the page itself (it must open offline);
//   - the morph and the sphere maps are shown (vertex counts; sphere vertices on the unit sphere;
//     the sphere panels' pictures);
//   - the slider moves the morph: End and Home on the focused slider set t = 1 and t = 0 (the
//     morph target's influence follows), a drag to the middle gives 0 < t < 1, and the three
//     screenshots differ (in more than 1% of their pixels; "the same" is less than 0.5%);
//   - play advances t and pause stops it; the wireframe toggle changes the picture.
// Writes DIR/t0.png, DIR/t1.png, DIR/thalf.png (the morph canvas), DIR/sphere_a.png,
// DIR/sphere_b.png and DIR/result.json (timings, frames per second while playing, state, checks).
import { chromium } from 'playwright-core';
import { mkdirSync, writeFileSync, statSync } from 'node:fs';
import { resolve } from 'node:path';
import { pathToFileURL } from 'node:url';

const args = { files: [], chromium: process.env.SM_CHROMIUM || '/usr/bin/chromium' };
for (let i = 2; i < process.argv.length; i++) {
  const a = process.argv[i];
  if (a === '--page') args.page = process.argv[++i];
  else if (a === '--out') args.out = process.argv[++i];
  else if (a === '--chromium') args.chromium = process.argv[++i];
  else if (a === '--files') while (i + 1 < process.argv.length && !process.argv[i + 1].startsWith('--')) args.files.push(process.argv[++i]);
  else {
    console.error('check_viewer.mjs: unknown argument ' + a);
    process.exit(2);
  }
}
if (!args.page || !args.out) {
  console.error('usage: node check_viewer.mjs --page PAGE.html --out DIR [--files A.glb ...] [--chromium PATH]');
  process.exit(2);
}
mkdirSync(args.out, { recursive: true });

const checks = [];
const check = (ok, what, detail = '') => {
  checks.push({ ok: !!ok, what, detail });
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}${detail ? ': ' + detail : ''}`);
  return ok;
};

const pageUrl = pathToFileURL(resolve(args.page)).href;
const launchStart = Date.now();
const browser = await chromium.launch({
  executablePath: args.chromium,
  headless: true,
  // WebGL through SwiftShader (no GPU); no background traffic on a closed network.
  args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist',
         '--disable-background-networking', '--disable-component-update', '--disable-sync', '--no-first-run'],
});
const result = { page: args.page, bytes: statSync(args.page).size, launch_ms: Date.now() - launchStart };
try {
  const context = await browser.newContext({ viewport: { width: 1100, height: 760 }, deviceScaleFactor: 1 });
  const page = await context.newPage();
  const consoleErrors = [], warnings = [], requests = [];
  page.on('console', (m) => {
    if (m.type() === 'error') consoleErrors.push(m.text());
    else if (m.type() === 'warning') warnings.push(m.text());
  });
  page.on('pageerror', (e) => consoleErrors.push('page error: ' + e.message));
  page.on('request', (r) => {
    if (r.url() !== pageUrl && !r.url().startsWith('data:') && !r.url().startsWith('blob:')) requests.push(r.url());
  });
  await context.route(/^(?!file:|data:|blob:)/, (route) => route.abort());  // nothing leaves the machine

  const t0 = Date.now();
  await page.goto(pageUrl, { waitUntil: 'load' });
  if (args.files.length) {
    await page.waitForFunction(() => window.smViewer?.ready, null, { timeout: 60000 });
    check((await page.evaluate(() => window.smViewer.state().source)) === 'none', 'the standalone page opens empty');
    await page.setInputFiles('#files', args.files);
    await page.waitForFunction(() => window.smViewer?.ready && window.smViewer.state().source === 'files', null,
                               { timeout: 60000 });
  } else {
    await page.waitForFunction(() => window.smViewer?.ready || window.smViewer?.error, null, { timeout: 60000 });
  }
  result.ready_ms = Date.now() - t0;
  result.timings = await page.evaluate(() => window.smViewer.timings);
  const st = () => page.evaluate(() => window.smViewer.state());
  const rendered = () => page.evaluate(() => window.smViewer.rendered());
  const error = await page.evaluate(() => window.smViewer.error);
  check(!error, 'the page loads its data', error ?? '');

  let s = await st();
  result.initial = s;
  check(s.morph && s.morph.hasTarget, 'the morph is shown with its morph target', JSON.stringify(s.morph));
  check(s.t === 0 && s.influence === 0 && s.slider === 0, 'it opens at t = 0', `t ${s.t}, influence ${s.influence}`);
  for (const [i, name] of ['sphere_a', 'sphere_b'].entries()) {
    const sp = s.spheres[i];
    check(sp && sp.vertices > 0 && sp.maxRadiusError < 1e-5, `the spherical map ${name} is shown, on the unit sphere`,
          JSON.stringify(sp));
  }
  const canvas = page.locator('#morph-canvas');
  const shot = async (name) => {
    await rendered();
    const png = await canvas.screenshot({ path: resolve(args.out, name) });
    return png;
  };
  const png0 = await shot('t0.png');
  for (const name of ['sphere_a', 'sphere_b']) {
    const png = await page.locator(`#${name.replace('_', '-')}-canvas`).screenshot({ path: resolve(args.out, name + '.png') });
    // The unit sphere framed as the frames are covers about 2/3 of its square panel.
    const f = await foregroundFraction(page, png, s.background);
    check(f > 0.4, `the panel of ${name} shows the sphere`, `${f} of its pixels`);
  }

  // The slider, with the keyboard: End -> t = 1.
  const slider = page.locator('#t');
  await slider.focus();
  await page.keyboard.press('End');
  s = await st();
  check(s.t === 1 && s.influence === 1, 'End on the slider sets t = 1 and the morph target influence', `t ${s.t}, influence ${s.influence}`);
  const png1 = await shot('t1.png');
  const differ = async (a, b) => (await diffFraction(page, a, b)) > 0.01;  // > 1% of the pixels
  const same = async (a, b) => (await diffFraction(page, a, b)) < 0.005;
  check(await differ(png1, png0), 'the pictures at t = 0 and t = 1 differ', `${await diffFraction(page, png1, png0)} of the pixels`);

  // A mouse drag of the thumb to the middle of the slider.
  const box = await slider.boundingBox();
  await page.mouse.move(box.x + box.width - 3, box.y + box.height / 2);
  await page.mouse.down();
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2, { steps: 8 });
  await page.mouse.up();
  s = await st();
  check(s.t > 0.3 && s.t < 0.7 && s.influence === s.t, 'dragging the slider to its middle gives t near 0.5', `t ${s.t}, influence ${s.influence}`);
  const pngHalf = await shot('thalf.png');
  check((await differ(pngHalf, png0)) && (await differ(pngHalf, png1)), 'the picture at t = 0.5 differs from both ends');

  await slider.focus();
  await page.keyboard.press('Home');
  s = await st();
  check(s.t === 0 && s.influence === 0, 'Home on the slider sets t = 0', `t ${s.t}`);
  const png0again = await shot('t0_again.png');
  check(await same(png0again, png0), 'back at t = 0 the picture is the first one again');

  // Play, then pause.
  const before = await st();
  const playStart = Date.now();
  await page.locator('#play').click();
  await page.waitForTimeout(600);
  const playing = await st();
  result.play_fps = (1000 * (playing.frames[0] - before.frames[0])) / (Date.now() - playStart);
  check(playing.playing && playing.t > 0, 'play advances t', `t ${playing.t}`);
  await page.locator('#play').click();
  const paused = await st();
  await page.waitForTimeout(300);
  const later = await st();
  check(!paused.playing && later.t === paused.t, 'pause stops t', `${paused.t} then ${later.t}`);

  // The wireframe toggle, at t = 1.
  await slider.focus();
  await page.keyboard.press('End');
  await page.locator('#wireframe').check();
  s = await st();
  const pngWire = await shot('t1_wireframe.png');
  check(s.wireframe && (await differ(pngWire, png1)), 'the wireframe toggle changes the picture');
  await page.locator('#wireframe').uncheck();
  s = await st();
  const png1again = await shot('t1_again.png');
  check(!s.wireframe && (await same(png1again, png1)), 'unticked, the picture at t = 1 is the same as before');

  // Orbit: a drag on the canvas turns the camera; Reset view brings the first picture back.
  await slider.focus();
  await page.keyboard.press('Home');
  const cbox = await canvas.boundingBox();
  await page.mouse.move(cbox.x + cbox.width / 2, cbox.y + cbox.height / 2);
  await page.mouse.down();
  await page.mouse.move(cbox.x + cbox.width / 2 + 120, cbox.y + cbox.height / 2 + 40, { steps: 6 });
  await page.mouse.up();
  const pngOrbit = await shot('t0_orbit.png');
  check(await differ(pngOrbit, png0), 'a drag on the view orbits the camera');
  await page.locator('#reset-view').click();
  const pngReset = await shot('t0_reset.png');
  check(await same(pngReset, png0), 'Reset view returns to the frames\' camera');

  result.final = await st();
  result.console_errors = consoleErrors;
  result.warnings = warnings;
  result.requests = requests;
  check(consoleErrors.length === 0, 'no console error', consoleErrors.join(' | '));
  check(requests.length === 0, 'no request beyond the page itself', requests.join(' '));
  const box0 = await canvas.boundingBox();
  result.canvas = { width: box0.width, height: box0.height };
} catch (e) {
  check(false, 'the run finished', String(e?.stack ?? e));
} finally {
  await browser.close();
}
result.checks = checks;
writeFileSync(resolve(args.out, 'result.json'), JSON.stringify(result, null, 2));
const failed = checks.filter((c) => !c.ok).length;
console.log(`check_viewer: ${checks.length - failed} passed, ${failed} failed`);
process.exit(failed ? 1 : 0);

// The fraction of the pixels of a PNG that differ from the colour bg ('#rrggbb') by more than 8.
async function foregroundFraction(page, png, bg) {
  return page.evaluate(async ([b64, bg]) => {
    const img = new Image();
    img.src = 'data:image/png;base64,' + b64;
    await img.decode();
    const g = new OffscreenCanvas(img.width, img.height).getContext('2d');
    g.drawImage(img, 0, 0);
    const d = g.getImageData(0, 0, img.width, img.height).data;
    const c = [1, 3, 5].map((i) => parseInt(bg.slice(i, i + 2), 16));
    let n = 0;
    for (let i = 0; i < d.length; i += 4)
      if (Math.max(Math.abs(d[i] - c[0]), Math.abs(d[i + 1] - c[1]), Math.abs(d[i + 2] - c[2])) > 8) n++;
    return n / (img.width * img.height);
  }, [png.toString('base64'), bg]);
}

// The fraction of the pixels of two PNGs that differ by more than 8 in some channel (1 when their
// sizes differ), decoded by the browser.
async function diffFraction(page, a, b) {
  return page.evaluate(async ([a, b]) => {
    const load = async (b64) => {
      const img = new Image();
      img.src = 'data:image/png;base64,' + b64;
      await img.decode();
      const c = new OffscreenCanvas(img.width, img.height);
      const g = c.getContext('2d');
      g.drawImage(img, 0, 0);
      return g.getImageData(0, 0, img.width, img.height);
    };
    const [x, y] = [await load(a), await load(b)];
    if (x.width !== y.width || x.height !== y.height) return 1;
    let diff = 0;
    for (let i = 0; i < x.data.length; i += 4)
      if (Math.max(Math.abs(x.data[i] - y.data[i]), Math.abs(x.data[i + 1] - y.data[i + 1]), Math.abs(x.data[i + 2] - y.data[i + 2])) > 8) diff++;
    return diff / (x.width * x.height);
  }, [a.toString('base64'), b.toString('base64')]);
}
