// Drawing shared by the dashboard's field map and the review page's.

export function drawTramlines(g, f, X, Y) {
  // unsown rows (tramlines): the tyre track where a row would be, not a row to cover
  g.strokeStyle = "#8a6d4a"; g.lineWidth = 2; g.setLineDash([2, 4]);
  for (const r of f.tramlines || []) { g.beginPath(); g.moveTo(X(r[0][0]), Y(r[0][1])); g.lineTo(X(r[1][0]), Y(r[1][1])); g.stroke(); }
  g.setLineDash([]);
}
