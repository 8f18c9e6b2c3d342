// Live mode through the real run: `fast run scenarios/fct.yaml --view --view-pace 10` (URL parsed from
// its output). The streamed time advances, Pause holds it (unchanged over 1 s), Resume advances it
// again, Stop ends the run (the process exits). Screenshot kept.
//   node live.test.mjs --fast FAST --scenario scenarios/fct.yaml --out DIR --artifacts DIR
//
// One session, no retry: Pause must be answered within 5 s. (Runs once lost every control message
// when the run-control HYDRA client's 200 ms lease starved under load; it now holds a 10 s lease.)
import fs from 'node:fs';
import path from 'node:path';
import { check, launch, options, runSteps, sleep, spawnViewer, stop, waitReady } from './lib.mjs';
import { checkCanvas, checkPlots } from './checks.mjs';

const opt = options({ fast: 'fast', scenario: 'scenarios/fct.yaml', out: 'fct-live', artifacts: path.resolve('artifacts'), duration: '600', pace: '10' });
fs.mkdirSync(opt.artifacts, { recursive: true });
const art = (f) => path.join(opt.artifacts, f);
const now = (page) => page.evaluate(() => window.fastViewer.time());
const state = (page, s, timeout = 15000) => page.waitForFunction((want) => window.fastViewer.runState() === want, s, { timeout });

class ControlLost extends Error {}

let run = null;
const browser = await launch();
const { page } = browser;

async function session() {
  run = await spawnViewer(opt.fast, ['run', opt.scenario, '--duration', opt.duration, '--out', opt.out, '--overwrite', '--view', '--view-pace', opt.pace]);
  check(/^http:\/\/127\.0\.0\.1:\d+\/\?token=[0-9a-f]{32}$/.test(run.url), `URL on loopback, with its token: ${run.url}`);
  await page.goto(run.url);
  await waitReady(page);
  check((await page.evaluate(() => window.fastViewer.mode())) === 'live', 'mode live');
  await state(page, 'running');
  await page.waitForFunction(() => window.fastViewer.frames() > 0, null, { timeout: 15000 });
  const a = await now(page);
  await sleep(1200);
  const b = await now(page);
  check(b > a, `streamed time advanced ${a} -> ${b}`);
  await page.click('#pause');
  try {
    await state(page, 'paused', 5000);
  } catch {
    throw new ControlLost('no "paused" state 5 s after Pause');
  }
  await sleep(500);
  const c = await now(page);
  await sleep(1000);
  const d = await now(page);
  check(d === c, `paused: time ${c} then ${d}`);
  await page.click('#resume');
  await state(page, 'running');
  await sleep(1200);
  const e = await now(page);
  check(e > d, `resumed: time advanced ${d} -> ${e}`);
  return { a, b, c, d, e };
}

let times = null;
await runSteps('browser_live', [
  ['fast run --view: the streamed time advances, pause holds it, resume advances it', async () => {
    times = await session();
  }],
  ['the live page draws the robots and their series', async () => {
    check(times, 'a live session ran');
    await checkCanvas(page, art('live-canvas.png'));
    await page.waitForFunction(() => window.fastViewer.series().propellant === 3, null, { timeout: 10000 });
    await checkPlots(page, { spacecraft: 3 });
    await page.screenshot({ path: art('live.png') });
  }],
  ['stop ends the run', async () => {
    check(times, 'a live session ran');
    await page.click('#stop');
    await state(page, 'stopped');
    const exited = new Promise((r) => {
      if (run.proc.exitCode !== null || run.proc.signalCode !== null) r(run.proc.exitCode);
      else run.proc.once('exit', (c) => r(c));
    });
    let timer;
    const code = await Promise.race([exited, new Promise((r) => { timer = setTimeout(() => r('running'), 20000); })]);
    clearTimeout(timer);
    check(code !== 'running', `fast run exited after stop (${code})`);
    check(browser.errors.length === 0, `no page error: ${browser.errors.join('; ')}`);
  }],
]);

await browser.close();
if (run) await stop(run.proc);
