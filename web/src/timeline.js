// The run document's frames (web/PROTOCOL.md), looked up at any time: the frame at or before t and
// the fraction of the way to the next, positions interpolated linearly, attitudes by slerp.

export function frameAt(ts, t) {
  const n = ts.length;
  if (n === 0) return { i: -1, a: 0 };
  if (t <= ts[0]) return { i: 0, a: 0 };
  if (t >= ts[n - 1]) return { i: n - 1, a: 0 };
  let lo = 0;
  let hi = n - 1;
  while (hi - lo > 1) {
    const mid = (lo + hi) >> 1;
    if (ts[mid] <= t) lo = mid;
    else hi = mid;
  }
  const span = ts[hi] - ts[lo];
  return { i: lo, a: span > 0 ? (t - ts[lo]) / span : 0 };
}

export function lerp3(p, q, a, out) {
  out[0] = p[0] + (q[0] - p[0]) * a;
  out[1] = p[1] + (q[1] - p[1]) * a;
  out[2] = p[2] + (q[2] - p[2]) * a;
  return out;
}

/** Position of body `b` of spacecraft frames `sf` at frame lookup {i, a}, into out [x, y, z]. */
export function bodyPosition(sf, b, f, out) {
  const pos = sf.bodies[b].position_m;
  const p = pos[f.i];
  if (!p) return null;
  const q = f.a > 0 && pos[f.i + 1] ? pos[f.i + 1] : p;
  return lerp3(p, q, f.a, out);
}
