// The viewer page alone, against the synthesised fixture (fixture.mjs) served by a node server (no
// `fast`): replay of 3 robots in the room (canvas, plots, slider, follow, no external request), 30
// spacecraft in space, and the live stream (time advances, pause holds it, resume, stop).
//   node page.test.mjs --viewer build/web/viewer.html --artifacts DIR
import fs from 'node:fs';
import path from 'node:path';
import { check, fixtureServer, launch, options, runSteps, sleep, waitReady } from './lib.mjs';
import { checkCanvas, checkPlots, checkPlotsDrawn, checkSlider } from './checks.mjs';
import { makeDocument } from './fixture.mjs';

const opt = options({ viewer: path.resolve('web/viewer.html'), artifacts: path.resolve('artifacts') });
fs.mkdirSync(opt.artifacts, { recursive: true });
const art = (f) => path.join(opt.artifacts, f);

const browser = await launch();
const { page } = browser;
const servers = [];
const serve = async (doc, o) => {
  const s = await fixtureServer(opt.viewer, doc, o);
  servers.push(s);
  return s;
};

await runSteps('browser_page', [
  ['room fixture: the page loads from its server alone', async () => {
    const s = await serve(makeDocument({ kind: 'room', spacecraft: 3, duration: 120 }));
    await page.goto(s.url);
    await waitReady(page);
    check((await page.evaluate(() => window.fastViewer.mode())) === 'replay', 'mode replay');
    const foreign = browser.requests.filter((u) => !u.startsWith(s.url) && !u.startsWith('data:'));
    check(foreign.length === 0, `no request outside the server: ${foreign.join(', ')}`);
    check(browser.errors.length === 0, `no page error: ${browser.errors.join('; ')}`);
  }],
  ['room fixture: canvas not blank', async () => {
    await checkCanvas(page, art('page-room-canvas.png'));
  }],
  ['room fixture: one series per robot', async () => {
    await checkPlots(page, { spacecraft: 3, links: 4 });
    await checkPlotsDrawn(page);
  }],
  ['room fixture: the slider moves time and robots', async () => {
    await checkSlider(page);
    await page.screenshot({ path: art('page-room.png') });
  }],
  ['room fixture: links dashed while dropping, plumes while firing', async () => {
    // fixture.mjs: every third link drops over (50 %, 60 %) of the run; thrusters fire in bursts.
    const at = (t) => page.evaluate((x) => { window.fastViewer.setTime(x); return [window.fastViewer.linksDropping(), window.fastViewer.plumes()]; }, t);
    const [d10] = await at(10);
    const [d66] = await at(66);
    check(d10 === 0, `no link dropping at 10 s (${d10})`);
    check(d66 === 2, `2 of the 4 links dropping at 66 s (${d66})`);
    let firing = 0;
    for (const t of [5, 17, 29, 41]) firing = Math.max(firing, (await at(t))[1]);
    check(firing > 0, `plumes drawn (${firing})`);
  }],
  ['room fixture: play advances the time, follow keeps the robot in view', async () => {
    await page.evaluate(() => window.fastViewer.setTime(10));
    await page.click('#play');
    await sleep(600);
    const t = await page.evaluate(() => window.fastViewer.time());
    check(t > 10, `time ${t} advanced while playing`);
    await page.click('#play');
    await page.selectOption('#follow', { label: 'robot2' });
    await sleep(200);
    check((await page.locator('#legend .sel').textContent()).startsWith('robot2'), 'robot2 selected');
  }],
  ['space fixture: 30 spacecraft with stars', async () => {
    const s = await serve(makeDocument({ kind: 'space', spacecraft: 30, duration: 60 }));
    await page.goto(s.url);
    await waitReady(page);
    await page.evaluate(() => window.fastViewer.setTime(30));
    await checkCanvas(page, art('page-space-canvas.png'));
    await checkPlots(page, { spacecraft: 30, links: 58 });
  }],
  ['live fixture: time advances, pause holds it, resume advances, stop', async () => {
    const s = await serve(makeDocument({ kind: 'room', spacecraft: 3, duration: 600 }), { live: true, rate: 10 });
    await page.goto(s.url);
    await waitReady(page);
    check((await page.evaluate(() => window.fastViewer.mode())) === 'live', 'mode live');
    await page.waitForFunction(() => window.fastViewer.runState() === 'running');
    const a = await page.evaluate(() => window.fastViewer.time());
    await sleep(1000);
    const b = await page.evaluate(() => window.fastViewer.time());
    check(b > a, `streamed time advanced ${a} -> ${b}`);
    await page.click('#pause');
    await page.waitForFunction(() => window.fastViewer.runState() === 'paused');
    await sleep(300);
    const c = await page.evaluate(() => window.fastViewer.time());
    await sleep(1000);
    const d = await page.evaluate(() => window.fastViewer.time());
    check(d === c, `paused: time held at ${c} (then ${d})`);
    await page.click('#resume');
    await page.waitForFunction(() => window.fastViewer.runState() === 'running');
    await sleep(1000);
    const e = await page.evaluate(() => window.fastViewer.time());
    check(e > d, `resumed: time advanced ${d} -> ${e}`);
    await checkCanvas(page, art('page-live-canvas.png'));
    await page.screenshot({ path: art('page-live.png') });
    await page.click('#stop');
    await page.waitForFunction(() => window.fastViewer.runState() === 'stopped');
  }],
]);

await browser.close();
for (const s of servers) await s.close();
