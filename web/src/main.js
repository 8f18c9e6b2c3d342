// FAST run viewer (issue 8). Gets the run document (web/PROTOCOL.md) from the inline #fast-run
// element (report.html), else from /api/run (fast view; live: true -> the /ws stream), and shows it:
// the 3D view, the time slider and play/pause, the plots, the summary and the events.
// Test hook: window.fastViewer (see the end of this file).
import { Scene3D } from './scene.js';
import { Plots } from './plots.js';
import { renderSummary } from './summary.js';
import { colorOf } from './colors.js';

const $ = (id) => document.getElementById(id);

function message(text) {
  $('message').textContent = text || '';
}

async function loadDocument() {
  const inline = $('fast-run');
  if (inline) return { doc: JSON.parse(inline.textContent), source: 'report' };
  if (location.protocol === 'http:' || location.protocol === 'https:') {
    const r = await fetch('/api/run', { cache: 'no-store' });
    if (!r.ok) throw new Error(`GET /api/run: HTTP ${r.status}`);
    const doc = await r.json();
    return { doc, source: doc.live ? 'live' : 'replay' };
  }
  throw new Error('no run document: open a run\'s report.html, or serve it with `fast view RUN_DIR`');
}

/** Fills in what a document may leave out (a live run's first document has no frames yet). */
function normalise(doc) {
  doc.spacecraft = doc.spacecraft || [];
  for (const sc of doc.spacecraft) {
    sc.bodies = sc.bodies && sc.bodies.length ? sc.bodies : [{ name: 'body', box_m: [1, 1, 1] }];
    sc.thrusters = sc.thrusters || [];
    sc.wheels = sc.wheels || [];
  }
  doc.links = doc.links || [];
  const fr = (doc.frames = doc.frames || {});
  fr.t_s = fr.t_s || [];
  fr.spacecraft = fr.spacecraft || [];
  doc.spacecraft.forEach((sc, i) => {
    const sf = (fr.spacecraft[i] = fr.spacecraft[i] || {});
    sf.bodies = sf.bodies || [];
    sc.bodies.forEach((_, k) => {
      const b = (sf.bodies[k] = sf.bodies[k] || {});
      b.position_m = b.position_m || [];
      b.attitude = b.attitude || [];
    });
    sf.thrust = sf.thrust || [];
  });
  fr.links_dropping = fr.links_dropping || [];
  doc.series = doc.series || [];
  doc.events = doc.events || [];
  doc.environment = doc.environment || { kind: 'space', wall_radius_m: null };
  return doc;
}

class Viewer {
  constructor(doc, source) {
    this.doc = normalise(doc);
    this.source = source;
    this.live = source === 'live';
    this.runState = this.live ? 'connecting' : 'finished';
    this.playing = false;
    this.speed = Number($('speed').value) || 30;
    this.liveFollow = true;
    this.renders = [];
    this.lastShown = 0;
    this.dirtyPlots = false;
    this.lastPlotRefresh = 0;
    const ts = this.doc.frames.t_s;
    this.t = ts.length ? ts[0] : 0;
    this.scene = new Scene3D($('scene'), this.doc);
    this.plots = new Plots($('plots'), this.doc, (t) => this.setTime(t));
    this.ui();
    this.updateRange();
    if (this.live) this.setTime(this.tEnd());
    else this.setTime(this.t);
    renderSummary($('summary'), this.doc.summary);
    this.renderEvents();
    if (this.live) this.connect();
    this.last = performance.now();
    requestAnimationFrame((now) => this.tick(now));
    setInterval(() => {
      const f = this.fps();
      $('fps').textContent = f > 0 ? `${f} fps` : 'idle';
    }, 500);
  }

  t0() {
    const ts = this.doc.frames.t_s;
    return ts.length ? ts[0] : 0;
  }

  tEnd() {
    const ts = this.doc.frames.t_s;
    return ts.length ? ts[ts.length - 1] : 0;
  }

  ui() {
    const doc = this.doc;
    $('scenario').textContent = doc.scenario || (doc.summary && doc.summary.scenario) || '';
    $('scenario').dataset.scenario = $('scenario').textContent;
    $('mode').textContent = this.source;
    $('mode').dataset.mode = this.source;
    document.body.dataset.mode = this.source;
    $('play').addEventListener('click', () => this.setPlaying(!this.playing));
    const slider = $('slider');
    slider.addEventListener('input', () => {
      const v = Number(slider.value);
      this.liveFollow = this.live && v >= this.tEnd() - 1e-9;
      this.setTime(v);
    });
    $('speed').addEventListener('change', () => { this.speed = Number($('speed').value) || 1; });
    const follow = $('follow');
    doc.spacecraft.forEach((sc, i) => {
      const o = document.createElement('option');
      o.value = String(i);
      o.textContent = sc.name;
      follow.appendChild(o);
    });
    follow.addEventListener('change', () => this.setFollow(follow.value === '' ? -1 : Number(follow.value)));
    $('trails').addEventListener('change', () => { this.scene.showTrails = $('trails').checked; });
    const legend = $('legend');
    if (doc.spacecraft.length <= 24) {
      doc.spacecraft.forEach((sc, i) => {
        const d = document.createElement('div');
        d.dataset.spacecraft = sc.name;
        d.innerHTML = `<span class="sw" style="background:${colorOf(i)}"></span>`;
        d.appendChild(document.createTextNode(sc.name + (sc.leader ? ' (leader)' : '')));
        d.addEventListener('click', () => this.setFollow(this.scene.follow === i ? -1 : i));
        legend.appendChild(d);
      });
    } else legend.textContent = `${doc.spacecraft.length} spacecraft, ${doc.links.length} links`;
    const canvas = $('scene');
    let down = null;
    canvas.addEventListener('pointerdown', (e) => { down = [e.offsetX, e.offsetY]; });
    canvas.addEventListener('pointerup', (e) => {
      if (!down || Math.hypot(e.offsetX - down[0], e.offsetY - down[1]) > 4) return;
      const i = this.scene.pick(e.offsetX, e.offsetY);
      if (i >= 0) this.setFollow(i);
    });
    window.addEventListener('keydown', (e) => {
      if (e.key === ' ' && e.target === document.body) { e.preventDefault(); this.setPlaying(!this.playing); }
    });
    if (this.live) {
      $('live-controls').hidden = false;
      for (const c of ['pause', 'resume', 'stop']) $(c).addEventListener('click', () => this.control(c));
      this.showState();
    }
  }

  setFollow(i) {
    this.scene.update(this.t);
    if (i < 0) this.scene.home_();
    else this.scene.setFollow(i);
    $('follow').value = i < 0 ? '' : String(i);
    for (const d of $('legend').children) d.classList.toggle('sel', d.dataset.spacecraft === (this.doc.spacecraft[i] || {}).name);
  }

  setPlaying(p) {
    if (p && !this.live && this.t >= this.tEnd()) this.t = this.t0();
    this.playing = p;
    $('play').textContent = p ? 'Pause' : 'Play';
    $('play').dataset.playing = String(p);
  }

  updateRange() {
    const s = $('slider');
    s.min = String(this.t0());
    s.max = String(this.tEnd());
  }

  setTime(t) {
    const t0 = this.t0();
    const t1 = this.tEnd();
    this.t = Math.min(t1, Math.max(t0, Number.isFinite(t) ? t : t0));
    this.scene.update(this.t);
    this.showTime();
  }

  showTime() {
    const s = $('slider');
    if (document.activeElement !== s || this.playing || (this.live && this.liveFollow)) s.value = String(this.t);
    const tm = $('time');
    tm.textContent = `${this.t.toFixed(1)} s / ${this.tEnd().toFixed(1)} s`;
    tm.dataset.t = String(this.t);
    this.plots.setTime(this.t);
  }

  tick(now) {
    const dt = Math.min(0.25, Math.max(0, (now - this.last) / 1000));
    this.last = now;
    const before = this.t;
    if (this.playing) {
      let t = this.t + dt * this.speed;
      if (t >= this.tEnd()) {
        t = this.tEnd();
        if (this.live) this.liveFollow = true;
        else this.setPlaying(false);
      }
      this.t = t;
    }
    if (this.live && this.liveFollow) this.t = this.tEnd();
    const w0 = performance.now();
    this.scene.update(this.t);
    const drawn = this.scene.render(this.playing || this.alwaysRender);
    if (drawn) this.jsMs = 0.9 * (this.jsMs || 0) + 0.1 * (performance.now() - w0);
    // The time's text, the slider and the plots' time lines: at most 10 times a second while playing
    // or live (each is a layout and a repaint of the page besides the 3D view's).
    if (this.t !== before || this.rangeChanged) this.timePending = true;
    this.rangeChanged = false;
    if (this.timePending && (!(this.playing || this.live) || now - this.lastShown > 100)) {
      this.timePending = false;
      this.lastShown = now;
      this.showTime();
    }
    if (this.dirtyPlots && now - this.lastPlotRefresh > 500) {
      this.dirtyPlots = false;
      this.lastPlotRefresh = now;
      this.plots.refresh();
      this.plots.setTime(this.t);
    }
    if (drawn) this.renders.push(now);
    while (this.renders.length && this.renders[0] < now - 1000) this.renders.shift();
    requestAnimationFrame((n) => this.tick(n));
  }

  fps() {
    const r = this.renders;
    if (r.length < 2 || performance.now() - r[r.length - 1] > 500) return 0;
    return Math.round(((r.length - 1) * 1000) / (r[r.length - 1] - r[0]) * 10) / 10;
  }

  renderEvents() {
    const ol = $('events');
    ol.innerHTML = '';
    for (const e of this.doc.events) {
      const li = document.createElement('li');
      li.dataset.t = String(e.t_s);
      li.textContent = `${Number(e.t_s).toFixed(1)} s  ${e.kind || ''}${e.spacecraft ? ' ' + e.spacecraft : ''}: ${e.text || ''}`;
      li.addEventListener('click', () => { this.liveFollow = false; this.setTime(e.t_s); });
      ol.appendChild(li);
    }
    if (!this.doc.events.length) ol.innerHTML = '<li class="none">none</li>';
  }

  // ---- live mode -------------------------------------------------------------------------------
  connect() {
    const url = `${location.protocol === 'https:' ? 'wss' : 'ws'}://${location.host}/ws`;
    const ws = (this.ws = new WebSocket(url));
    ws.onmessage = (e) => {
      let m;
      try { m = JSON.parse(e.data); } catch { return; }
      if (m.type === 'frame') this.onFrame(m);
      else if (m.type === 'state') { this.runState = m.run_state; this.showState(); }
      else if (m.type === 'error') message(`server: ${m.message || 'error'}`);
      else if (m.type === 'summary') { this.doc.summary = m.summary; renderSummary($('summary'), m.summary); }
    };
    ws.onclose = () => {
      if (this.runState !== 'stopped') message('stream closed');
      this.wsClosed = true;
      this.showState();
    };
    ws.onerror = () => message('stream error');
  }

  control(command) {
    if (this.ws && this.ws.readyState === WebSocket.OPEN) this.ws.send(JSON.stringify({ type: 'control', command }));
  }

  showState() {
    const s = $('run-state');
    s.textContent = this.runState;
    s.dataset.state = this.runState;
    const open = this.ws && this.ws.readyState === WebSocket.OPEN && !this.wsClosed;
    $('pause').disabled = !open || this.runState !== 'running';
    $('resume').disabled = !open || this.runState !== 'paused';
    $('stop').disabled = !open || this.runState === 'stopped';
  }

  onFrame(m) {
    const doc = this.doc;
    const fr = doc.frames;
    const ts = fr.t_s;
    if (typeof m.t_s === 'number' && Array.isArray(m.spacecraft)) {
      const last = ts.length ? ts[ts.length - 1] : -Infinity;
      if (m.t_s >= last) {
        const replace = m.t_s === last;
        if (!replace) ts.push(m.t_s);
        const put = (arr, v) => { if (replace) arr[arr.length - 1] = v; else arr.push(v); };
        doc.spacecraft.forEach((sc, i) => {
          const s = m.spacecraft[i] || {};
          const sf = fr.spacecraft[i];
          sc.bodies.forEach((_, k) => {
            const b = (s.bodies || [])[k] || {};
            const prevP = sf.bodies[k].position_m[sf.bodies[k].position_m.length - 1] || [0, 0, 0];
            const prevA = sf.bodies[k].attitude[sf.bodies[k].attitude.length - 1] || [1, 0, 0, 0];
            put(sf.bodies[k].position_m, b.position_m || prevP);
            put(sf.bodies[k].attitude, b.attitude || prevA);
          });
          put(sf.thrust, s.thrust || []);
        });
        put(fr.links_dropping, m.links_dropping || []);
        this.scene.appendTrails();
        this.rangeChanged = true;
        this.updateRange();
      }
    }
    for (const s of m.series || []) {
      let mine = doc.series.find((x) => x.plot === s.plot && x.label === s.label);
      if (!mine) {
        mine = { plot: s.plot, label: s.label, unit: s.unit, t_s: [], y: [] };
        doc.series.push(mine);
      }
      const tt = Array.isArray(s.t_s) ? s.t_s : [s.t_s];
      const yy = Array.isArray(s.y) ? s.y : [s.y];
      for (let k = 0; k < tt.length; k++) {
        if (mine.t_s.length && tt[k] <= mine.t_s[mine.t_s.length - 1]) continue;
        mine.t_s.push(tt[k]);
        mine.y.push(yy[k]);
      }
      this.dirtyPlots = true;
    }
    if (m.events && m.events.length) {
      doc.events.push(...m.events);
      this.renderEvents();
      this.dirtyPlots = true;
    }
  }
}

async function start() {
  const hook = (window.fastViewer = { ready: false, error: null });
  try {
    const { doc, source } = await loadDocument();
    const v = new Viewer(doc, source);
    Object.assign(hook, {
      viewer: v,
      mode: () => v.source,
      time: () => v.t,
      range: () => [v.t0(), v.tEnd()],
      frames: () => v.doc.frames.t_s.length,
      setTime: (t) => { v.liveFollow = false; v.setTime(t); return v.t; },
      play: () => v.setPlaying(true),
      pause: () => v.setPlaying(false),
      playing: () => v.playing,
      runState: () => v.runState,
      positions: () => v.doc.spacecraft.map((s, i) => ({ name: s.name, position: v.scene.scPos[i] ? v.scene.scPos[i].slice() : null })),
      linksDropping: () => v.scene.linksDropping,
      plumes: () => v.scene.plumes.count,
      fps: () => v.fps(),
      // Milliseconds of the page's own work per drawn frame (posing and submitting the scene), averaged.
      frameMs: () => Math.round((v.jsMs || 0) * 100) / 100,
      // Draw every animation frame even when nothing changed (bench/view measures the drawing).
      renderAlways: (on = true) => { v.alwaysRender = on; },
      series: () => Object.fromEntries([...document.querySelectorAll('[data-plot]')].map((e) => [e.dataset.plot, Number(e.dataset.seriesCount)])),
      follow: (name) => v.setFollow(v.doc.spacecraft.findIndex((s) => s.name === name)),
    });
    hook.ready = true;
    document.body.dataset.ready = 'true';
  } catch (e) {
    hook.error = String((e && e.message) || e);
    document.body.dataset.error = hook.error;
    message(hook.error);
    $('mode').textContent = 'no data';
    console.error(e);
  }
}

if (document.readyState === 'loading') document.addEventListener('DOMContentLoaded', start);
else start();
