// The plots beside the view (uPlot): one per `plot` name of the run document's series, events as
// vertical markers, the displayed time as a red line. Each container: data-plot=NAME and
// data-series-count=number of series drawn.
import uPlot from 'uplot';
import { colorOf } from './colors.js';

export const PLOTS = [
  { name: 'formation_error', title: 'Formation error', unit: 'm' },
  { name: 'sclk_offset', title: 'SCLK offset: truth and estimate', unit: 's' },
  { name: 'isc', title: 'ISC messages per link (cumulative)', unit: 'messages' },
  { name: 'propellant', title: 'Propellant used', unit: 'kg' },
  { name: 'wheel_speed', title: 'Reaction wheel speeds', unit: 'rad/s' },
];

const DASHES = [undefined, [6, 3], [2, 3]];

/** Colour and dash of a series, from the spacecraft (or link) it is about. */
function styleOf(doc, plot, label) {
  const names = doc.spacecraft.map((s) => s.name);
  const scIndex = (s) => names.indexOf(s);
  if (plot === 'isc') {
    const m = /^(.*)->(.*) (sent|delivered|dropped)$/.exec(label);
    const li = m ? (doc.links || []).findIndex((l) => l.from === m[1] && l.to === m[2]) : -1;
    const kind = m ? ['sent', 'delivered', 'dropped'].indexOf(m[3]) : 0;
    return { stroke: colorOf(li >= 0 ? li : 0), dash: DASHES[kind], width: kind === 2 ? 2 : 1.25 };
  }
  const sp = label.lastIndexOf(' ');
  let i = scIndex(label);
  let sub = 0;
  if (i < 0 && sp > 0) {
    i = scIndex(label.slice(0, sp));
    const rest = label.slice(sp + 1);
    if (plot === 'sclk_offset') sub = rest === 'estimate' ? 1 : 0;
    else if (plot === 'wheel_speed') {
      const sc = doc.spacecraft[i];
      sub = sc && sc.wheels ? Math.max(0, sc.wheels.indexOf(rest)) % 3 : 0;
    }
  }
  return { stroke: colorOf(Math.max(0, i)), dash: DASHES[sub], width: 1.25 };
}

function sameTimes(list) {
  const t0 = list[0].t_s;
  for (const s of list) {
    if (s.t_s === t0) continue;
    if (s.t_s.length !== t0.length) return false;
    for (let k = 0; k < t0.length; k++) if (s.t_s[k] !== t0[k]) return false;
  }
  return true;
}

function dataOf(list) {
  if (list.length === 0) return [[]];
  if (sameTimes(list)) return [list[0].t_s.slice(), ...list.map((s) => s.y.slice())];
  return uPlot.join(list.map((s) => [s.t_s, s.y]));
}

export class Plots {
  constructor(container, doc, onPick) {
    this.container = container;
    this.doc = doc;
    this.onPick = onPick;
    this.items = [];
    this.t = 0;
    for (const p of PLOTS) this.items.push(this.make(p));
    this.ro = new ResizeObserver(() => this.resize());
    this.ro.observe(container);
  }

  seriesOf(name) {
    return (this.doc.series || []).filter((s) => s.plot === name);
  }

  make(p) {
    const box = document.createElement('div');
    box.className = 'plot';
    box.dataset.plot = p.name;
    const h = document.createElement('h3');
    h.textContent = `${p.title} (${p.unit})`;
    box.appendChild(h);
    const body = document.createElement('div');
    box.appendChild(body);
    this.container.appendChild(box);
    const item = { p, box, body, plot: null, labels: [] };
    this.fill(item);
    return item;
  }

  width() {
    return Math.max(240, (this.container.clientWidth || 540) - 20);
  }

  /** (Re)creates the plot when its series changed, else only its data. */
  fill(item) {
    const list = this.seriesOf(item.p.name);
    const labels = list.map((s) => s.label);
    item.box.dataset.seriesCount = String(list.length);
    item.box.dataset.seriesLabels = labels.join('|');
    const points = list.reduce((n, s) => n + s.t_s.length, 0);
    item.box.dataset.points = String(points);
    if (list.length === 0) {
      if (item.plot) { item.plot.destroy(); item.plot = null; }
      item.body.innerHTML = '<div class="empty">no data in this run</div>';
      item.labels = [];
      return;
    }
    const data = dataOf(list);
    if (item.plot && labels.join('|') === item.labels.join('|')) {
      item.plot.setData(data);
      this.marker(item);
      return;
    }
    if (item.plot) item.plot.destroy();
    item.body.innerHTML = '';
    item.labels = labels;
    const self = this;
    const opts = {
      width: this.width(),
      height: list.length > 30 ? 150 : 170,
      scales: { x: { time: false } },
      legend: { show: list.length <= 40, live: true },
      cursor: { drag: { x: true, y: false } },
      axes: [
        { label: 's', labelSize: 14, size: 30 },
        { size: 60, values: (u, vals) => vals.map((v) => (v == null ? '' : Math.abs(v) >= 1e4 || (Math.abs(v) < 1e-3 && v !== 0) ? v.toExponential(1) : +v.toPrecision(4))) },
      ],
      series: [{ label: 't (s)' }, ...list.map((s) => {
        const st = styleOf(this.doc, item.p.name, s.label);
        return { label: s.label, stroke: st.stroke, dash: st.dash, width: st.width, spanGaps: true, points: { show: false } };
      })],
      hooks: {
        draw: [(u) => self.drawEvents(u)],
        setSize: [() => self.marker(item)],
      },
    };
    item.plot = new uPlot(opts, data, item.body);
    item.now = document.createElement('div');
    item.now.className = 'now';
    item.plot.over.appendChild(item.now);
    item.plot.over.addEventListener('dblclick', () => {});
    item.plot.over.addEventListener('click', (e) => {
      const u = item.plot;
      if (u.select && u.select.width > 2) return;
      const rect = u.over.getBoundingClientRect();
      const t = u.posToVal(e.clientX - rect.left, 'x');
      if (Number.isFinite(t) && this.onPick) this.onPick(t);
    });
    this.marker(item);
  }

  drawEvents(u) {
    const ev = this.doc.events || [];
    if (!ev.length) return;
    const ctx = u.ctx;
    const { top, height } = u.bbox;
    ctx.save();
    ctx.strokeStyle = 'rgba(120,60,160,0.75)';
    ctx.fillStyle = 'rgba(120,60,160,0.9)';
    ctx.setLineDash([3, 3]);
    ctx.lineWidth = Math.max(1, devicePixelRatio || 1);
    ctx.font = `${Math.round(10 * (devicePixelRatio || 1))}px sans-serif`;
    const [x0, x1] = [u.scales.x.min, u.scales.x.max];
    for (const e of ev) {
      if (!(e.t_s >= x0 && e.t_s <= x1)) continue;
      const x = Math.round(u.valToPos(e.t_s, 'x', true));
      ctx.beginPath();
      ctx.moveTo(x, top);
      ctx.lineTo(x, top + height);
      ctx.stroke();
      ctx.fillText(e.kind || 'event', x + 3, top + 11 * (devicePixelRatio || 1));
    }
    ctx.restore();
  }

  marker(item) {
    const u = item.plot;
    if (!u || !item.now) return;
    // The plotting area's size from uPlot's box (canvas pixels), not from the DOM: reading
    // clientWidth here would force a layout of the page on every time step.
    const w = u.bbox.width / uPlot.pxRatio;
    const h = u.bbox.height / uPlot.pxRatio;
    const x = u.valToPos(this.t, 'x');
    const ok = Number.isFinite(x) && x >= 0 && x <= w + 0.5;
    item.now.style.display = ok ? 'block' : 'none';
    item.now.style.left = `${x}px`;
    item.now.style.height = `${h}px`;
  }

  setTime(t) {
    this.t = t;
    for (const it of this.items) this.marker(it);
  }

  refresh() {
    for (const it of this.items) this.fill(it);
  }

  resize() {
    const w = this.width();
    for (const it of this.items) if (it.plot && Math.abs(it.plot.width - w) > 1) it.plot.setSize({ width: w, height: it.plot.height });
  }
}
