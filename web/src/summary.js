// The summary table: summary.json as written by `fast run`, whatever its fields: scalars as
// name/value rows, nested objects as groups, arrays of objects (the spacecraft) as a table.

function fmt(v) {
  if (v === null || v === undefined) return '-';
  if (typeof v === 'number') {
    if (Number.isInteger(v)) return String(v);
    const a = Math.abs(v);
    return a !== 0 && (a < 1e-3 || a >= 1e6) ? v.toExponential(3) : String(+v.toPrecision(5));
  }
  if (typeof v === 'boolean') return v ? 'yes' : 'no';
  if (Array.isArray(v)) return v.map(fmt).join(', ');
  if (typeof v === 'object') return JSON.stringify(v);
  return String(v);
}

function el(tag, text, cls) {
  const e = document.createElement(tag);
  if (text !== undefined) e.textContent = text;
  if (cls) e.className = cls;
  return e;
}

export function renderSummary(box, summary) {
  box.innerHTML = '';
  if (!summary || typeof summary !== 'object') {
    box.textContent = 'no summary yet (the run is going on)';
    return;
  }
  const kv = el('table');
  kv.id = 'summary-table';
  const row = (k, v) => {
    const tr = el('tr');
    tr.appendChild(el('th', k));
    tr.appendChild(el('td', fmt(v)));
    tr.dataset.key = k;
    kv.appendChild(tr);
  };
  const tables = [];
  for (const [k, v] of Object.entries(summary)) {
    if (Array.isArray(v) && v.length && v.every((x) => x && typeof x === 'object' && !Array.isArray(x))) {
      tables.push([k, v]);
    } else if (v && typeof v === 'object' && !Array.isArray(v)) {
      for (const [k2, v2] of Object.entries(v)) row(`${k}.${k2}`, v2);
    } else row(k, v);
  }
  box.appendChild(kv);
  for (const [k, rows] of tables) {
    const cols = [];
    for (const r of rows) for (const c of Object.keys(r)) if (!cols.includes(c)) cols.push(c);
    const t = el('table');
    t.dataset.key = k;
    const cap = el('caption', k);
    cap.style.textAlign = 'left';
    cap.style.fontWeight = '600';
    t.appendChild(cap);
    const hr = el('tr');
    for (const c of cols) hr.appendChild(el('th', c));
    t.appendChild(hr);
    for (const r of rows) {
      const tr = el('tr');
      for (const c of cols) tr.appendChild(el('td', fmt(r[c])));
      t.appendChild(tr);
    }
    box.appendChild(t);
  }
}
