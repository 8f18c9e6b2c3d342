// Synthesises a run document (web/PROTOCOL.md, format fast-run-view/1) without a simulator: FCT-like
// robots on the 12.19 m floor or spacecraft in deep space, flying a rotating ring. Used by the browser
// tests' static server before/without `fast view`, and by bench/view (100 spacecraft).
//   node tests/browser/fixture.mjs [--kind room|space] [--spacecraft N] [--duration S] [--out FILE]
import fs from 'node:fs';

const ROBOT_BODIES = [
  { name: 'translation_stage', box_m: [1.2, 1.2, 0.25], z: 0.2 },
  { name: 'vertical_stage', box_m: [0.4, 0.4, 0.3], z: 0.75 },
  { name: 'attitude_platform', box_m: [1.1, 1.1, 0.06], z: 1.0 },
];
const SPACE_BODIES = [
  { name: 'bus', box_m: [1.6, 1.6, 1.2], z: 0 },
  { name: 'solar_array', box_m: [4.0, 0.05, 1.0], z: 0 },
];

function robotThrusters() {
  const arms = [[0.55, 0], [0, 0.55], [-0.55, 0], [0, -0.55]];
  const out = [];
  let k = 1;
  for (const [x, y] of arms) {
    const tangent = [-y / 0.55, x / 0.55, 0];
    for (const d of [tangent, tangent.map((v) => -v), [0, 0, 1], [0, 0, -1]]) {
      out.push({ name: `t${String(k++).padStart(2, '0')}`, body: 2, position_m: [x, y, 0], direction: d.map((v) => v + 0) });
    }
  }
  return out;
}

function spaceThrusters() {
  const out = [];
  let k = 1;
  for (const ax of [0, 1, 2]) {
    for (const s of [1, -1]) {
      const p = [0, 0, 0];
      p[ax] = 0.8 * s;
      const d = [0, 0, 0];
      d[ax] = -s;
      out.push({ name: `t${String(k++).padStart(2, '0')}`, body: 0, position_m: p, direction: d });
    }
  }
  return out;
}

function quatZ(a) {
  return [Math.cos(a / 2), 0, 0, Math.sin(a / 2)];
}

export function makeDocument({ kind = 'room', spacecraft = 3, duration = 120, rate = 2 } = {}) {
  const n = spacecraft;
  const room = kind === 'room';
  const names = Array.from({ length: n }, (_, i) => (room ? `robot${i + 1}` : `sc${String(i + 1).padStart(3, '0')}`));
  const bodies = room ? ROBOT_BODIES : SPACE_BODIES;
  const thrusters = room ? robotThrusters() : spaceThrusters();
  const wheels = ['rw_x', 'rw_y', 'rw_z'];
  const links = [];
  for (let i = 1; i < n; i++) {
    links.push({ from: names[0], to: names[i] });
    links.push({ from: names[i], to: names[0] });
  }
  const frames = Math.floor(duration * rate) + 1;
  const t = Array.from({ length: frames }, (_, i) => i / rate);
  const radius = room ? 1.5 : 20 + n * 0.6;
  // Slot i on a ring; the ring rotates by 60 deg over [20%, 60%] of the run.
  const ang = (i, tt) => {
    const f = Math.min(1, Math.max(0, (tt - 0.2 * duration) / (0.4 * duration)));
    return (2 * Math.PI * i) / n + (Math.PI / 3) * (f * f * (3 - 2 * f));
  };
  const pos = (i, tt) => {
    const a = ang(i, tt);
    const err = 0.4 * Math.exp(-tt / 15);
    const z = room ? 0 : 3 * Math.sin((2 * Math.PI * i) / n * 3 + tt / 30);
    return [radius * Math.cos(a) + err * Math.cos(3 * i + 1), radius * Math.sin(a) + err * Math.sin(3 * i + 1), z];
  };
  const scFrames = names.map((_, i) => {
    const bf = bodies.map((b, bi) => ({ position_m: [], attitude: [] }));
    const thrust = [];
    for (const tt of t) {
      const p = pos(i, tt);
      const yaw = ang(i, tt) + 0.05 * Math.sin(tt / 7 + i);
      bodies.forEach((b, bi) => {
        bf[bi].position_m.push([p[0], p[1], p[2] + b.z]);
        bf[bi].attitude.push(quatZ(yaw));
      });
      thrust.push(thrusters.map((_, k) => {
        const v = Math.sin(tt * 1.3 + i * 0.7 + k * 1.9);
        return v > 0.6 ? Math.round((v - 0.6) * 250) / 100 : 0;
      }));
    }
    return { bodies: bf, thrust };
  });
  const dropping = t.map((tt) => links.map((_, l) => tt > 0.5 * duration && tt < 0.6 * duration && l % 3 === 0));
  const st = t.filter((_, i) => i % 1 === 0);
  const series = [];
  for (let i = 1; i < n; i++) {
    series.push({ plot: 'formation_error', label: names[i], unit: 'm', t_s: st, y: st.map((tt) => 0.4 * Math.exp(-tt / 15) + 0.002 * (1 + Math.sin(tt / 3 + i))) });
  }
  names.forEach((name, i) => {
    const off0 = (i - 1) * 0.003;
    const drift = (i - 1) * 10e-6;
    series.push({ plot: 'sclk_offset', label: `${name} truth`, unit: 's', t_s: st, y: st.map((tt) => off0 + drift * tt) });
    if (i > 0) series.push({ plot: 'sclk_offset', label: `${name} estimate`, unit: 's', t_s: st, y: st.map((tt) => off0 + drift * tt + 2e-5 * Math.sin(tt + i)) });
  });
  links.forEach((l, li) => {
    let sent = 0, del = 0, drop = 0;
    const ys = [], yd = [], yx = [];
    st.forEach((tt, k) => {
      sent += 10;
      if (dropping[k][li]) drop += 10; else del += 10;
      ys.push(sent); yd.push(del); yx.push(drop);
    });
    series.push({ plot: 'isc', label: `${l.from}->${l.to} sent`, unit: 'messages', t_s: st, y: ys });
    series.push({ plot: 'isc', label: `${l.from}->${l.to} delivered`, unit: 'messages', t_s: st, y: yd });
    series.push({ plot: 'isc', label: `${l.from}->${l.to} dropped`, unit: 'messages', t_s: st, y: yx });
  });
  names.forEach((name, i) => {
    series.push({ plot: 'propellant', label: name, unit: 'kg', t_s: st, y: st.map((tt) => 0.0001 * tt * (1 + 0.1 * i)) });
    wheels.forEach((w, k) => {
      series.push({ plot: 'wheel_speed', label: `${name} ${w}`, unit: 'rad/s', t_s: st, y: st.map((tt) => 50 * Math.sin(tt / 20 + k + i) + 10 * k) });
    });
  });
  const events = [
    { t_s: 0.2 * duration, kind: 'manoeuvre', spacecraft: names[0], text: 'rotate 60 deg' },
    { t_s: 0.5 * duration, kind: 'isc', spacecraft: names[Math.min(1, n - 1)], text: 'link outage' },
  ];
  const summary = {
    scenario: room ? 'fct-fixture' : 'space-fixture',
    seed: 1,
    mode: 'lockstep',
    duration_s: duration,
    wall_s: duration / 20,
    realtime_factor: 20,
    spacecraft: names.map((name, i) => ({ name, propellant_used_kg: 0.0001 * duration * (1 + 0.1 * i), messages_sent: 10 * frames, reached_wall: false })),
    formation: { rms_error_m: 0.0021, max_error_m: 0.4, settling_s: 0.1 * duration },
    isc: { sent: 10 * frames * links.length, delivered: 10 * frames * links.length, dropped: 0 },
  };
  return {
    format: 'fast-run-view/1',
    live: false,
    summary,
    scenario: summary.scenario,
    environment: room ? { kind: 'room', wall_radius_m: 6.096 } : { kind: 'space', wall_radius_m: null },
    spacecraft: names.map((name, i) => ({
      name,
      leader: i === 0,
      bodies: bodies.map((b) => ({ name: b.name, box_m: b.box_m })),
      thrusters,
      wheels,
    })),
    links,
    frames: { t_s: t, spacecraft: scFrames, links_dropping: dropping },
    series,
    events,
  };
}

if (import.meta.url === `file://${process.argv[1]}`) {
  const args = process.argv.slice(2);
  const opt = (name, def) => {
    const i = args.indexOf(`--${name}`);
    return i >= 0 ? args[i + 1] : def;
  };
  const doc = makeDocument({ kind: opt('kind', 'room'), spacecraft: Number(opt('spacecraft', 3)), duration: Number(opt('duration', 120)) });
  const text = JSON.stringify(doc);
  const out = opt('out', null);
  if (out) fs.writeFileSync(out, text);
  else process.stdout.write(text);
}
