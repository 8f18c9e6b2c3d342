// Shared by the browser tests and bench/view: headless Debian Chromium through playwright-core, a PNG
// decoder for pixel statistics, `fast` child processes whose printed viewer URL is awaited, and a small
// node server of the viewer and a fixture document (with a simulated live stream) for work without
// `fast view`.
import { createRequire } from 'node:module';
import { spawn } from 'node:child_process';
import crypto from 'node:crypto';
import fs from 'node:fs';
import http from 'node:http';
import os from 'node:os';
import path from 'node:path';
import zlib from 'node:zlib';
import { fileURLToPath } from 'node:url';

export const here = path.dirname(fileURLToPath(import.meta.url));
export const root = path.resolve(here, '..', '..');

function loadPlaywright() {
  const require = createRequire(path.join(process.env.FAST_WEB_DIR || path.join(root, 'web'), 'package.json'));
  return require('playwright-core');
}

export const CHROMIUM = process.env.FAST_CHROMIUM || '/usr/bin/chromium';

/** A headless Chromium with a fresh profile; returns {context, page, close}. */
export async function launch({ width = 1400, height = 900 } = {}) {
  const { chromium } = loadPlaywright();
  const profile = fs.mkdtempSync(path.join(os.tmpdir(), 'fast-chromium-'));
  const context = await chromium.launchPersistentContext(profile, {
    executablePath: CHROMIUM,
    headless: true,
    viewport: { width, height },
    deviceScaleFactor: 1,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync',
      '--enable-unsafe-swiftshader', '--use-angle=swiftshader'],
  });
  const page = context.pages()[0] || (await context.newPage());
  const errors = [];
  page.on('pageerror', (e) => errors.push(String(e)));
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  const requests = [];
  page.on('request', (r) => requests.push(r.url()));
  return {
    context, page, errors, requests,
    async close() {
      const t0 = Date.now();
      await page.goto('about:blank', { timeout: 5000 }).catch(() => {});
      await context.close().catch(() => {});
      if (process.env.FAST_BROWSER_DEBUG) console.log(`browser closed in ${Date.now() - t0} ms`);
      fs.rmSync(profile, { recursive: true, force: true });
    },
  };
}

/** Waits for window.fastViewer.ready (or its error). */
export async function waitReady(page, timeout = 20000) {
  await page.waitForFunction(() => window.fastViewer && (window.fastViewer.ready || window.fastViewer.error), null, { timeout });
  const err = await page.evaluate(() => window.fastViewer.error);
  if (err) throw new Error(`viewer: ${err}`);
}

// ---- PNG ------------------------------------------------------------------------------------------
/** Decodes an 8-bit, non-interlaced PNG (what Chromium's screenshots are) into RGBA. */
export function decodePNG(buf) {
  if (buf.readUInt32BE(0) !== 0x89504e47) throw new Error('not a PNG');
  let off = 8;
  let width = 0, height = 0, depth = 0, type = 0, interlace = 0;
  const idat = [];
  while (off < buf.length) {
    const len = buf.readUInt32BE(off);
    const kind = buf.toString('ascii', off + 4, off + 8);
    const data = buf.subarray(off + 8, off + 8 + len);
    if (kind === 'IHDR') {
      width = data.readUInt32BE(0); height = data.readUInt32BE(4);
      depth = data[8]; type = data[9]; interlace = data[12];
    } else if (kind === 'IDAT') idat.push(data);
    else if (kind === 'IEND') break;
    off += 12 + len;
  }
  if (depth !== 8 || interlace !== 0 || ![2, 6].includes(type)) throw new Error(`PNG: unsupported depth ${depth} type ${type} interlace ${interlace}`);
  const bpp = type === 6 ? 4 : 3;
  const raw = zlib.inflateSync(Buffer.concat(idat));
  const stride = width * bpp;
  const out = Buffer.alloc(width * height * 4);
  let prev = Buffer.alloc(stride);
  for (let y = 0; y < height; y++) {
    const f = raw[y * (stride + 1)];
    const line = Buffer.from(raw.subarray(y * (stride + 1) + 1, (y + 1) * (stride + 1)));
    for (let x = 0; x < stride; x++) {
      const a = x >= bpp ? line[x - bpp] : 0;
      const b = prev[x];
      const c = x >= bpp ? prev[x - bpp] : 0;
      let v = line[x];
      if (f === 1) v += a;
      else if (f === 2) v += b;
      else if (f === 3) v += (a + b) >> 1;
      else if (f === 4) {
        const p = a + b - c;
        const pa = Math.abs(p - a), pb = Math.abs(p - b), pc = Math.abs(p - c);
        v += pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
      }
      line[x] = v & 255;
    }
    for (let x = 0; x < width; x++) {
      out[(y * width + x) * 4] = line[x * bpp];
      out[(y * width + x) * 4 + 1] = line[x * bpp + 1];
      out[(y * width + x) * 4 + 2] = line[x * bpp + 2];
      out[(y * width + x) * 4 + 3] = bpp === 4 ? line[x * bpp + 3] : 255;
    }
    prev = line;
  }
  return { width, height, data: out };
}

/** Variance of the luminance over the image (0 for a blank one), and the number of distinct colours. */
export function pixelStats(png) {
  const { data, width, height } = png;
  const n = width * height;
  let s = 0, s2 = 0;
  const colours = new Set();
  for (let i = 0; i < n; i++) {
    const l = 0.299 * data[i * 4] + 0.587 * data[i * 4 + 1] + 0.114 * data[i * 4 + 2];
    s += l; s2 += l * l;
    if (i % 7 === 0) colours.add((data[i * 4] << 16) | (data[i * 4 + 1] << 8) | data[i * 4 + 2]);
  }
  const mean = s / n;
  return { mean, variance: s2 / n - mean * mean, colours: colours.size };
}

// ---- fast -----------------------------------------------------------------------------------------
/** Spawns `fast ARGS...` and resolves when it prints `viewer: http://...` with {proc, url, output}. */
export function spawnViewer(fast, args, { timeout = 60000, env } = {}) {
  return new Promise((resolve, reject) => {
    const proc = spawn(fast, args, { stdio: ['ignore', 'pipe', 'pipe'], env: { ...process.env, ...env } });
    let output = '';
    let done = false;
    const timer = setTimeout(() => finish(new Error(`no viewer URL from ${fast} ${args.join(' ')} in ${timeout} ms:\n${output}`)), timeout);
    const finish = (err, url) => {
      if (done) return;
      done = true;
      clearTimeout(timer);
      if (err) { proc.kill('SIGTERM'); reject(err); } else resolve({ proc, url, output: () => output });
    };
    const on = (d) => {
      output += d.toString();
      const m = /viewer: (http:\/\/[^\s]+)/.exec(output);
      if (m) finish(null, m[1]);
    };
    proc.stdout.on('data', on);
    proc.stderr.on('data', on);
    proc.on('exit', (code) => finish(new Error(`${fast} ${args.join(' ')} exited ${code} before printing the viewer URL:\n${output}`)));
  });
}

/** Stops a child process (SIGTERM, then SIGKILL after 5 s) and waits for it. */
export function stop(proc, signal = 'SIGTERM') {
  return new Promise((resolve) => {
    if (proc.exitCode !== null || proc.signalCode !== null) return resolve(proc.exitCode);
    const t = setTimeout(() => proc.kill('SIGKILL'), 5000);
    proc.once('exit', (code) => { clearTimeout(t); resolve(code); });
    proc.kill(signal);
  });
}

/** Runs a command to its end; rejects on a non-zero exit. */
export function run(cmd, args, { timeout = 300000 } = {}) {
  return new Promise((resolve, reject) => {
    const proc = spawn(cmd, args, { stdio: ['ignore', 'pipe', 'pipe'] });
    let output = '';
    proc.stdout.on('data', (d) => { output += d; });
    proc.stderr.on('data', (d) => { output += d; });
    const t = setTimeout(() => proc.kill('SIGKILL'), timeout);
    proc.on('exit', (code) => {
      clearTimeout(t);
      if (code === 0) resolve(output);
      else reject(new Error(`${cmd} ${args.join(' ')} exited ${code}:\n${output}`));
    });
  });
}

// ---- a node server of the viewer and a fixture ---------------------------------------------------
function wsFrame(text) {
  const payload = Buffer.from(text);
  const n = payload.length;
  const head = n < 126 ? Buffer.from([0x81, n]) : n < 65536 ? Buffer.from([0x81, 126, n >> 8, n & 255]) : (() => {
    const b = Buffer.alloc(10); b[0] = 0x81; b[1] = 127; b.writeBigUInt64BE(BigInt(n), 2); return b;
  })();
  return Buffer.concat([head, payload]);
}

function wsParse(buf) {
  const msgs = [];
  let off = 0;
  while (buf.length - off >= 2) {
    const op = buf[off] & 15;
    let len = buf[off + 1] & 127;
    const masked = buf[off + 1] & 128;
    let p = off + 2;
    if (len === 126) { if (buf.length < p + 2) break; len = buf.readUInt16BE(p); p += 2; }
    else if (len === 127) { if (buf.length < p + 8) break; len = Number(buf.readBigUInt64BE(p)); p += 8; }
    const mask = masked ? buf.subarray(p, p + 4) : null;
    if (masked) p += 4;
    if (buf.length < p + len) break;
    const data = Buffer.from(buf.subarray(p, p + len));
    if (mask) for (let i = 0; i < len; i++) data[i] ^= mask[i & 3];
    msgs.push({ op, data });
    off = p + len;
  }
  return { msgs, rest: buf.subarray(off) };
}

/**
 * Serves `viewerHtml` at / and `doc` at /api/run on 127.0.0.1 (port 0 = any). With live: true the
 * document's frames are streamed over /ws as a run would (`rate` simulated seconds per wall second),
 * obeying pause/resume/stop. Returns {url, close}.
 */
export function fixtureServer(viewerHtml, doc, { live = false, rate = 10 } = {}) {
  const html = fs.readFileSync(viewerHtml);
  const full = doc;
  const clients = new Set();
  let state = 'running';
  let k = 0; // frames sent so far
  const ts = full.frames.t_s;
  const frameMsg = (i) => ({
    type: 'frame',
    t_s: ts[i],
    spacecraft: full.frames.spacecraft.map((sf) => ({
      bodies: sf.bodies.map((b) => ({ position_m: b.position_m[i], attitude: b.attitude[i] })),
      thrust: sf.thrust[i],
    })),
    links_dropping: full.frames.links_dropping[i],
    series: full.series.map((s) => ({ plot: s.plot, label: s.label, unit: s.unit, t_s: [s.t_s[i]], y: [s.y[i]] })).filter((s) => s.t_s[0] !== undefined),
    events: full.events.filter((e) => e.t_s > (i ? ts[i - 1] : -1) && e.t_s <= ts[i]),
  });
  const broadcast = (m) => { const f = wsFrame(JSON.stringify(m)); for (const c of clients) c.write(f); };
  let timer = null;
  let t0 = Date.now();
  if (live) {
    timer = setInterval(() => {
      if (state !== 'running') { t0 = Date.now() - (ts[k] || 0) / rate * 1000; return; }
      const simT = ((Date.now() - t0) / 1000) * rate;
      while (k < ts.length && ts[k] <= simT) broadcast(frameMsg(k++));
      if (k >= ts.length) { state = 'stopped'; broadcast({ type: 'state', run_state: state, t_s: ts[ts.length - 1] }); broadcast({ type: 'summary', summary: full.summary }); clearInterval(timer); }
    }, 33);
  }
  const server = http.createServer((req, res) => {
    const u = new URL(req.url, 'http://x');
    if (u.pathname === '/' || u.pathname === '/index.html') {
      res.writeHead(200, { 'content-type': 'text/html; charset=utf-8' });
      res.end(html);
    } else if (u.pathname === '/api/run') {
      let body = full;
      if (live) {
        const frames = { t_s: ts.slice(0, k), spacecraft: full.frames.spacecraft.map((sf) => ({ bodies: sf.bodies.map((b) => ({ position_m: b.position_m.slice(0, k), attitude: b.attitude.slice(0, k) })), thrust: sf.thrust.slice(0, k) })), links_dropping: full.frames.links_dropping.slice(0, k) };
        body = { ...full, live: true, summary: null, frames, series: full.series.map((s) => ({ ...s, t_s: s.t_s.slice(0, k), y: s.y.slice(0, k) })), events: full.events.filter((e) => k > 0 && e.t_s <= ts[k - 1]) };
      }
      res.writeHead(200, { 'content-type': 'application/json' });
      res.end(JSON.stringify(body));
    } else {
      res.writeHead(404);
      res.end('not found');
    }
  });
  server.on('upgrade', (req, sock) => {
    if (!live || new URL(req.url, 'http://x').pathname !== '/ws') { sock.destroy(); return; }
    const key = req.headers['sec-websocket-key'];
    const accept = crypto.createHash('sha1').update(key + '258EAFA5-E914-47DA-95CA-C5AB0DC85B11').digest('base64');
    sock.write(`HTTP/1.1 101 Switching Protocols\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Accept: ${accept}\r\n\r\n`);
    clients.add(sock);
    sock.write(wsFrame(JSON.stringify({ type: 'state', run_state: state, t_s: k ? ts[k - 1] : 0 })));
    let pending = Buffer.alloc(0);
    sock.on('data', (d) => {
      const { msgs, rest } = wsParse(Buffer.concat([pending, d]));
      pending = rest;
      for (const m of msgs) {
        if (m.op === 8) { sock.end(); continue; }
        if (m.op !== 1) continue;
        let c;
        try { c = JSON.parse(m.data.toString()); } catch { continue; }
        if (c.type !== 'control' || state === 'stopped') continue;
        if (c.command === 'pause') state = 'paused';
        else if (c.command === 'resume') state = 'running';
        else if (c.command === 'stop') state = 'stopped';
        broadcast({ type: 'state', run_state: state, t_s: k ? ts[k - 1] : 0 });
      }
    });
    sock.on('close', () => clients.delete(sock));
    sock.on('error', () => clients.delete(sock));
  });
  return new Promise((resolve) => {
    server.listen(0, '127.0.0.1', () => {
      resolve({
        url: `http://127.0.0.1:${server.address().port}/`,
        close: () => new Promise((r) => {
          clearInterval(timer);
          for (const c of clients) c.destroy();
          server.close(() => r());
          server.closeAllConnections();
        }),
      });
    });
  });
}

/** Minimal assertion helpers and a runner that prints `N passed, N failed`. */
export function check(cond, what) {
  if (!cond) throw new Error(`check failed: ${what}`);
}

/** Runs named steps in order; prints `ok`/`not ok` per step and `NAME: N passed, N failed`. */
export async function runSteps(name, steps) {
  let passed = 0;
  let failed = 0;
  for (const [what, fn] of steps) {
    const t0 = Date.now();
    try {
      await fn();
      passed++;
      console.log(`ok - ${what} (${Date.now() - t0} ms)`);
    } catch (e) {
      failed++;
      console.log(`not ok - ${what}\n  ${String((e && e.stack) || e).split('\n').join('\n  ')}`);
    }
  }
  console.log(`${name}: ${passed} passed, ${failed} failed`);
  process.exitCode = failed ? 1 : 0;
}

/** --name VALUE options of the command line. */
export function options(defaults) {
  const out = { ...defaults };
  const a = process.argv.slice(2);
  for (let i = 0; i < a.length; i++) {
    if (a[i].startsWith('--')) out[a[i].slice(2)] = a[i + 1] !== undefined && !a[i + 1].startsWith('--') ? a[++i] : true;
  }
  return out;
}

/** Screenshot of an element as decoded pixels (and saved to `file` when given). */
export async function shotStats(locator, file) {
  const png = await locator.screenshot(file ? { path: file } : {});
  return pixelStats(decodePNG(png));
}

/** Clicks the time slider at `fraction` of its width (as a user would) and returns the displayed time. */
export async function clickSlider(page, fraction) {
  const box = await page.locator('#slider').boundingBox();
  await page.mouse.click(box.x + 8 + (box.width - 16) * fraction, box.y + box.height / 2);
  await page.waitForTimeout(100);
  return Number(await page.locator('#time').getAttribute('data-t'));
}

export const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
