// RUN_DIR/report.html, written by `fast run`, opened from file:// with no server: the inline run
// document is read, the summary table is there, every plot is drawn, the 3D view is not blank and no
// request leaves the file.
//   node report.test.mjs --run-dir DIR --artifacts DIR
import fs from 'node:fs';
import path from 'node:path';
import { pathToFileURL } from 'node:url';
import { check, launch, options, runSteps, waitReady } from './lib.mjs';
import { checkCanvas, checkPlots, checkPlotsDrawn, checkSlider } from './checks.mjs';

const opt = options({ 'run-dir': 'fct-run', artifacts: path.resolve('artifacts') });
fs.mkdirSync(opt.artifacts, { recursive: true });
const art = (f) => path.join(opt.artifacts, f);
const report = path.resolve(opt['run-dir'], 'report.html');

const browser = await launch();
const { page } = browser;
const url = pathToFileURL(report).href;

await runSteps('browser_report', [
  ['report.html exists and inlines the run document', async () => {
    check(fs.existsSync(report), `${report} exists`);
    const html = fs.readFileSync(report, 'utf8');
    check(html.includes('id="fast-run"'), 'has the #fast-run element');
    check(!/<script[^>]+src=/i.test(html) && !/<link[^>]+href="http/i.test(html), 'no external script or stylesheet');
  }],
  ['opens from file:// with no server', async () => {
    await page.goto(url);
    await waitReady(page);
    check((await page.evaluate(() => window.fastViewer.mode())) === 'report', 'mode report');
    const foreign = browser.requests.filter((u) => !u.startsWith('file:') && !u.startsWith('data:'));
    check(foreign.length === 0, `no request outside the file: ${foreign.join(', ')}`);
  }],
  ['summary table', async () => {
    const rows = await page.locator('#summary tr').count();
    check(rows > 10, `${rows} summary rows`);
    const text = await page.locator('#summary').textContent();
    for (const k of ['formation.rms_error_m', 'robot1', 'robot2', 'robot3']) check(text.includes(k), `summary shows ${k}`);
  }],
  ['every plot is drawn, one series per robot', async () => {
    await checkPlots(page, { spacecraft: 3, links: 6 });
    await checkPlotsDrawn(page, opt.artifacts, 'report');
  }],
  ['3D view and slider work offline', async () => {
    await checkCanvas(page, art('report-canvas.png'));
    await checkSlider(page);
    await page.screenshot({ path: art('report.png'), fullPage: true });
    check(browser.errors.length === 0, `no page error: ${browser.errors.join('; ')}`);
  }],
]);

await browser.close();
