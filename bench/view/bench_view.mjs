// Frames per second of the viewer page in headless Chromium's software renderer (see CMakeLists.txt).
//   node bench_view.mjs --viewer viewer.html [--json FILE] [--seconds 6] [--spacecraft 3,100]
// For each count: a synthesised run (3: FCT robots in the room; more: spacecraft in deep space), played
// at 10x with every animation frame drawn; fps sampled every 0.5 s after 1.5 s of warm-up; the median.
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { fixtureServer, launch, options, sleep, waitReady } from '../../tests/browser/lib.mjs';
import { makeDocument } from '../../tests/browser/fixture.mjs';

const opt = options({ viewer: null, json: null, seconds: '6', spacecraft: '3,100', width: '1400', height: '900' });
if (!opt.viewer) throw new Error('--viewer viewer.html is required');
const counts = String(opt.spacecraft).split(',').map(Number);
const seconds = Number(opt.seconds);
const median = (a) => { const s = [...a].sort((x, y) => x - y); const m = s.length >> 1; return s.length % 2 ? s[m] : (s[m - 1] + s[m]) / 2; };

const rows = [];
const browser = await launch({ width: Number(opt.width), height: Number(opt.height) });
try {
  for (const n of counts) {
    const kind = n <= 3 ? 'room' : 'space';
    const doc = makeDocument({ kind, spacecraft: n, duration: 300 });
    const srv = await fixtureServer(opt.viewer, doc);
    try {
      const { page } = browser;
      await page.goto(srv.url);
      await waitReady(page, 60000);
      await page.evaluate(() => { window.fastViewer.setTime(60); window.fastViewer.renderAlways(true); document.getElementById('speed').value = '10'; document.getElementById('speed').dispatchEvent(new Event('change')); window.fastViewer.play(); });
      await sleep(1500);
      const samples = [];
      for (let k = 0; k < seconds * 2; k++) {
        await sleep(500);
        samples.push(await page.evaluate(() => window.fastViewer.fps()));
      }
      const info = await page.evaluate(() => {
        const c = document.getElementById('scene');
        const gl = c.getContext('webgl2');
        const ext = gl && gl.getExtension('WEBGL_debug_renderer_info');
        return { canvas: [c.width, c.height], renderer: gl ? String(gl.getParameter(ext ? ext.UNMASKED_RENDERER_WEBGL : gl.RENDERER)) : 'none', t: window.fastViewer.time() };
      });
      const row = { spacecraft: n, fps: Math.round(median(samples) * 10) / 10, environment: kind, bodies: n * doc.spacecraft[0].bodies.length, thrusters: n * doc.spacecraft[0].thrusters.length, links: doc.links.length, canvas_px: info.canvas, renderer: info.renderer, samples, load_average_1min: Math.round(os.loadavg()[0] * 100) / 100 };
      rows.push(row);
      console.log(`bench_view: ${n} spacecraft (${kind}): median ${row.fps} fps over ${seconds} s, canvas ${info.canvas.join('x')}, ${info.renderer}`);
    } finally {
      await srv.close();
    }
  }
} finally {
  await browser.close();
}
const text = `[\n${rows.map((r) => '  ' + JSON.stringify(r)).join(',\n')}\n]\n`;
if (opt.json) {
  fs.mkdirSync(path.dirname(path.resolve(opt.json)), { recursive: true });
  fs.writeFileSync(opt.json, text);
  console.log(`bench_view: wrote ${opt.json}`);
} else process.stdout.write(text);
