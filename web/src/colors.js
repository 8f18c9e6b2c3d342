// One colour per spacecraft, the same in the 3D view, the legend and the plots.
const PALETTE = ['#4e9af1', '#f28e2b', '#59c36a', '#e15759', '#b07aa1', '#edc948', '#76b7b2', '#ff9da7', '#9c755f', '#bab0ac'];

export function colorOf(i) {
  if (i < PALETTE.length) return PALETTE[i];
  const h = (i * 137.508) % 360;
  return `hsl(${h.toFixed(1)}, 65%, 58%)`;
}
