// The replay of a short FCT run through the real server: `fast view RUN_DIR --port 0` (URL parsed
// from its output). Canvas not blank, one series per robot, the slider moves the displayed time and
// the robots, the robots start where scenarios/fct.yaml puts them, nothing fetched from elsewhere.
//   node replay.test.mjs --fast FAST --run-dir DIR --artifacts DIR
import fs from 'node:fs';
import path from 'node:path';
import { check, launch, options, runSteps, spawnViewer, stop, waitReady } from './lib.mjs';
import { checkCanvas, checkPlots, checkPlotsDrawn, checkSlider } from './checks.mjs';

const opt = options({ fast: 'fast', 'run-dir': 'fct-run', artifacts: path.resolve('artifacts') });
fs.mkdirSync(opt.artifacts, { recursive: true });
const art = (f) => path.join(opt.artifacts, f);
// scenarios/fct.yaml: the robots' initial positions.
const INITIAL = { robot1: [1.2, 0.25], robot2: [-0.4, 1.1], robot3: [-1.0, -1.65] };

let viewer = null;
const browser = await launch();
const { page } = browser;

await runSteps('browser_replay', [
  ['fast view serves the run on loopback and the page loads it', async () => {
    viewer = await spawnViewer(opt.fast, ['view', opt['run-dir'], '--port', '0']);
    check(/^http:\/\/127\.0\.0\.1:\d+\/\?token=[0-9a-f]{32}$/.test(viewer.url), `URL on loopback, with its token: ${viewer.url}`);
    await page.goto(viewer.url);
    await waitReady(page);
    check((await page.evaluate(() => window.fastViewer.mode())) === 'replay', 'mode replay');
    check((await page.evaluate(() => window.fastViewer.frames())) >= 40, 'frames of 30 s at 2 a second');
    // The page's own fetch carried the token (the cookie its authenticated load set); without it the
    // document is 403 (asked from node, not the page, whose console would count the 403 as an error).
    const origin = new URL(viewer.url).origin + '/';
    const bare = (await fetch(origin + 'api/run')).status;
    check(bare === 403, `GET /api/run without the token: ${bare}`);
    const foreign = browser.requests.filter((u) => !u.startsWith(origin) && !u.startsWith('data:'));
    check(foreign.length === 0, `no request outside the server: ${foreign.join(', ')}`);
  }],
  ['the robots start where fct.yaml puts them', async () => {
    await page.evaluate(() => window.fastViewer.setTime(0));
    const pos = await page.evaluate(() => window.fastViewer.positions());
    check(pos.length === 3, `3 robots (${pos.map((p) => p.name)})`);
    for (const p of pos) {
      const want = INITIAL[p.name];
      check(want, `robot ${p.name} of fct.yaml`);
      const d = Math.hypot(p.position[0] - want[0], p.position[1] - want[1]);
      check(d < 0.05, `${p.name} at t=0: (${p.position.map((v) => v.toFixed(3))}) within 5 cm of (${want})`);
    }
  }],
  ['canvas not blank', async () => {
    await checkCanvas(page, art('replay-canvas.png'));
  }],
  ['plots: one series per robot, every plot drawn', async () => {
    await checkPlots(page, { spacecraft: 3, links: 6 });
    await checkPlotsDrawn(page, opt.artifacts, 'replay');
    // The ISC plot's cumulative counts end at the run's totals (summary.json's isc).
    const isc = await page.evaluate(() => {
      const d = window.fastViewer.viewer.doc;
      const end = (kind) => d.series.filter((s) => s.plot === 'isc' && s.label.endsWith(` ${kind}`)).reduce((n, s) => n + s.y[s.y.length - 1], 0);
      return { sent: end('sent'), delivered: end('delivered'), summary: d.summary.isc };
    });
    check(isc.sent === isc.summary.sent && isc.sent > 0, `ISC sent: plot ends at ${isc.sent}, summary ${isc.summary.sent}`);
    check(isc.delivered === isc.summary.delivered, `ISC delivered: plot ends at ${isc.delivered}, summary ${isc.summary.delivered}`);
  }],
  ['the slider moves the displayed time and the robots', async () => {
    await checkSlider(page, { minMove: 0.01 });
    await page.screenshot({ path: art('replay.png') });
  }],
  ['the summary table shows summary.json', async () => {
    const rows = await page.locator('#summary tr').count();
    check(rows > 10, `${rows} summary rows`);
    check((await page.locator('#summary').textContent()).includes('robot3'), 'per-robot table');
    check(browser.errors.length === 0, `no page error: ${browser.errors.join('; ')}`);
  }],
]);

await browser.close();
if (viewer) await stop(viewer.proc);
