// The cost per level as stacked bars of the weighted terms (Fig. 7 of the
// paper, with Cairn's mass and top terms), bottom level on the left.
const COLORS = { area: '#569cd6', energy: '#e67e3c', distance: '#6ebe64', normal: '#c86ec8',
                 mass: '#969696', top: '#dcc85a' };

export function drawCostChart(canvas, placements) {
  const context = canvas.getContext('2d');
  const { width, height } = canvas;
  context.clearRect(0, 0, width, height);
  context.fillStyle = '#1e2024';
  context.fillRect(0, 0, width, height);
  const levels = placements.map((p) => p.weighted_terms ?? []);
  const highest = Math.max(1e-9, ...levels.map((terms) => terms.reduce((sum, t) => sum + t.weighted, 0)));
  const bar = Math.min(40, (width - 20) / Math.max(1, levels.length) - 6);
  levels.forEach((terms, i) => {
    let y = height - 16;
    const x = 14 + i * (bar + 6);
    for (const term of terms) {
      const h = (term.weighted / highest) * (height - 30);
      context.fillStyle = COLORS[term.name] ?? '#888';
      context.fillRect(x, y - h, bar, h);
      y -= h;
    }
    context.fillStyle = '#9a9ca0';
    context.font = '10px sans-serif';
    context.fillText(String(i), x + bar / 2 - 3, height - 4);
  });
  let x = 8;
  context.font = '10px sans-serif';
  for (const [name, color] of Object.entries(COLORS)) {
    context.fillStyle = color;
    context.fillRect(x, 4, 8, 8);
    context.fillStyle = '#c8c8c8';
    context.fillText(name, x + 10, 12);
    x += 12 + context.measureText(name).width + 8;
  }
}
