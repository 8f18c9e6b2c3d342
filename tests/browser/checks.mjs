// What every browser test asserts of a loaded viewer page (replay, report, fixture).
import path from 'node:path';
import { check, clickSlider, shotStats } from './lib.mjs';

export const PLOT_NAMES = ['formation_error', 'sclk_offset', 'isc', 'propellant', 'wheel_speed'];

/** The 3D view is drawn: the canvas's luminance varies (a blank or one-colour canvas has 0). */
export async function checkCanvas(page, file) {
  await page.waitForTimeout(300);
  const s = await shotStats(page.locator('canvas#scene'), file);
  check(s.variance > 100, `canvas luminance variance ${s.variance.toFixed(1)} > 100`);
  check(s.colours > 20, `canvas has ${s.colours} distinct colours (> 20)`);
  return s;
}

/** One series per spacecraft (per non-leader for the formation error, per wheel for the wheels). */
export async function checkPlots(page, { spacecraft, wheels = 3, links = null }) {
  const counts = await page.evaluate(() => window.fastViewer.series());
  for (const p of PLOT_NAMES) check(p in counts, `plot ${p} present (${JSON.stringify(counts)})`);
  check(counts.propellant === spacecraft, `propellant: ${counts.propellant} series, one per spacecraft (${spacecraft})`);
  check(counts.formation_error === spacecraft - 1, `formation_error: ${counts.formation_error} series, one per follower (${spacecraft - 1})`);
  check(counts.wheel_speed === spacecraft * wheels, `wheel_speed: ${counts.wheel_speed} series (${spacecraft} x ${wheels})`);
  check(counts.sclk_offset >= spacecraft, `sclk_offset: ${counts.sclk_offset} series, a truth per spacecraft at least (${spacecraft})`);
  if (links !== null) check(counts.isc === links * 3, `isc: ${counts.isc} series, sent/delivered/dropped per link (${links} links)`);
  const labels = await page.evaluate(() => Object.fromEntries([...document.querySelectorAll('[data-plot]')].map((e) => [e.dataset.plot, e.dataset.seriesLabels.split('|')])));
  const names = await page.evaluate(() => window.fastViewer.positions().map((p) => p.name));
  for (const n of names) check(labels.propellant.includes(n), `propellant series of ${n}`);
  return counts;
}

/** Every plot is drawn: a uPlot canvas whose pixels vary. */
export async function checkPlotsDrawn(page, dir, tag) {
  for (const p of PLOT_NAMES) {
    const box = page.locator(`[data-plot="${p}"]`);
    await box.scrollIntoViewIfNeeded();
    check((await box.locator('canvas').count()) === 1, `plot ${p} has its canvas`);
    const s = await shotStats(box.locator('canvas'), dir ? path.join(dir, `${tag}-plot-${p}.png`) : undefined);
    check(s.variance > 50, `plot ${p}: canvas luminance variance ${s.variance.toFixed(1)} > 50`);
  }
  await page.locator('#plots').evaluate((e) => { e.scrollTop = 0; });
}

/** Moving the slider changes the displayed time and the spacecraft's positions. */
export async function checkSlider(page, { minMove = 0.01 } = {}) {
  const [t0, t1] = await page.evaluate(() => window.fastViewer.range());
  check(t1 > t0, `time range [${t0}, ${t1}]`);
  const a = await clickSlider(page, 0.05);
  const pa = await page.evaluate(() => window.fastViewer.positions());
  const textA = await page.locator('#time').textContent();
  const b = await clickSlider(page, 0.8);
  const pb = await page.evaluate(() => window.fastViewer.positions());
  const textB = await page.locator('#time').textContent();
  check(b - a > 0.5 * (t1 - t0), `slider moved the time from ${a} to ${b} (range ${t0}..${t1})`);
  check(Math.abs(a - (t0 + 0.05 * (t1 - t0))) < 0.1 * (t1 - t0), `time ${a} near 5 % of the range`);
  check(Math.abs(b - (t0 + 0.8 * (t1 - t0))) < 0.1 * (t1 - t0), `time ${b} near 80 % of the range`);
  check(textA !== textB, `#time text changed (${textA} -> ${textB})`);
  let moved = 0;
  pa.forEach((p, i) => {
    check(p.position && pb[i].position, `${p.name} has a position`);
    moved = Math.max(moved, Math.hypot(...p.position.map((v, k) => v - pb[i].position[k])));
  });
  check(moved > minMove, `positions changed: largest move ${moved.toFixed(4)} m > ${minMove} m`);
  return { a, b, pa, pb };
}
