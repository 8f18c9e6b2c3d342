// The README's screenshots: docs/img/viewer.png (fast view of a scenarios/fct.yaml run during the
// formation's rotation) and docs/img/report.png (that run's report.html from file://).
//   node tests/browser/screenshots.mjs --fast build/dev/apps/fast/fast [--duration 420] [--at 330]
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { pathToFileURL } from 'node:url';
import { launch, options, root, run, spawnViewer, stop, waitReady } from './lib.mjs';

const opt = options({ fast: path.join(root, 'build/dev/apps/fast/fast'), duration: '420', at: '330', out: path.join(root, 'docs/img') });
const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'fast-shots-'));
await run(opt.fast, ['run', path.join(root, 'scenarios/fct.yaml'), '--duration', opt.duration, '--out', dir]);
fs.mkdirSync(opt.out, { recursive: true });
const view = await spawnViewer(opt.fast, ['view', dir, '--port', '0']);
const b = await launch({ width: 1400, height: 860 });
try {
  await b.page.goto(view.url);
  await waitReady(b.page);
  await b.page.evaluate((t) => window.fastViewer.setTime(t), Number(opt.at));
  await b.page.waitForTimeout(800);
  await b.page.screenshot({ path: path.join(opt.out, 'viewer.png') });
  await b.page.goto(pathToFileURL(path.join(dir, 'report.html')).href);
  await waitReady(b.page);
  await b.page.evaluate((t) => window.fastViewer.setTime(t), Number(opt.duration));
  await b.page.waitForTimeout(800);
  await b.page.screenshot({ path: path.join(opt.out, 'report.png'), fullPage: true });
  console.log(`screenshots: ${path.join(opt.out, 'viewer.png')}, ${path.join(opt.out, 'report.png')}`);
} finally {
  await b.close();
  await stop(view.proc);
  fs.rmSync(dir, { recursive: true, force: true });
}
