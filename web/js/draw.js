// Every picture the page draws itself, as SVG: grid games (with the robot's path and the
// witness tour), the polygon editor's grid, line games and rays games. Each function draws
// what it is given into `target` and holds no state.
import { STEP, toFloat } from "./protocol.js";

const SVG_NS = "http://www.w3.org/2000/svg";

function svgEl(tag, attrs = {}) {
  const node = document.createElementNS(SVG_NS, tag);
  for (const [k, v] of Object.entries(attrs)) node.setAttribute(k, v);
  return node;
}

/** The ramp of the robot's path, first step to last. */
function ramp(t) {
  const stops = [[13, 71, 161], [123, 31, 162], [211, 47, 47], [239, 108, 0]];
  const x = Math.min(Math.max(t, 0), 1) * (stops.length - 1);
  const i = Math.min(Math.floor(x), stops.length - 2);
  const f = x - i;
  const c = stops[i].map((a, k) => Math.round(a + (stops[i + 1][k] - a) * f));
  return `rgb(${c[0]},${c[1]},${c[2]})`;
}

// ---------- a grid game ----------

/**
 * Draws a grid: `cells` maps "x,y" to true (free) or false (blocked); `visited` is a set of
 * "x,y"; `path` the robot's cells in order (empty: a polygon alone, no robot); `witness` an
 * optional closed walk (move letters).
 */
export function drawGrid(target, { cells, visited, path, witness }) {
  const keys = [...cells.keys()];
  const xy = keys.map((k) => k.split(",").map(Number));
  const xs = xy.map((p) => p[0]);
  const ys = xy.map((p) => p[1]);
  const minX = Math.min(...xs) - 1, maxX = Math.max(...xs) + 1;
  const minY = Math.min(...ys) - 1, maxY = Math.max(...ys) + 1;
  const cols = maxX - minX + 1, rows = maxY - minY + 1;
  const size = Math.max(6, Math.min(34, Math.floor(640 / Math.max(cols, rows))));
  const pad = 10;
  const W = cols * size + 2 * pad, H = rows * size + 2 * pad;
  const px = (x) => pad + (x - minX) * size;
  const py = (y) => pad + (maxY - y) * size;
  const svg = svgEl("svg", { width: W, height: H, viewBox: `0 0 ${W} ${H}`, class: "grid" });
  svg.append(svgEl("rect", { width: W, height: H, fill: "#e4e7ec" }));
  // Unknown cells stay the background; every known cell is one square.
  for (const [k, free] of cells) {
    const [x, y] = k.split(",").map(Number);
    const fill = !free ? "#37474f" : visited.has(k) ? "#cfe3fa" : "#ffffff";
    svg.append(svgEl("rect", {
      x: px(x) + 0.5, y: py(y) + 0.5, width: size - 1, height: size - 1, rx: size > 14 ? 2 : 0, fill,
    }));
  }
  // The start.
  svg.append(svgEl("rect", {
    x: px(0) + 2, y: py(0) + 2, width: size - 4, height: size - 4, fill: "none",
    stroke: "#2e7d32", "stroke-width": 2.5, rx: 3,
  }));
  if (size >= 14) {
    const s = svgEl("text", {
      x: px(0) + size / 2, y: py(0) + size / 2 + size * 0.16, "text-anchor": "middle",
      "font-size": size * 0.42, "font-weight": "bold", fill: "#2e7d32",
    });
    s.textContent = "S";
    svg.append(s);
  }
  const centre = ([x, y]) => [px(x) + size / 2, py(y) + size / 2];
  // The path, one segment per step, coloured from first to last.
  const n = path.length - 1;
  for (let i = 0; i < n; i++) {
    const [x1, y1] = centre(path[i]);
    const [x2, y2] = centre(path[i + 1]);
    svg.append(svgEl("line", {
      x1, y1, x2, y2, stroke: ramp(n <= 1 ? 1 : i / (n - 1)),
      "stroke-width": Math.max(2, size / 6), "stroke-linecap": "round", opacity: 0.9,
    }));
  }
  // The witness tour of OPT over the path, so both stay visible.
  if (witness) {
    // Drawn a little off the cell centres, beside the robot's path rather than on it.
    const shift = size * 0.2;
    const beside = (p) => centre(p).map((v) => v + shift);
    let pos = [0, 0];
    const pts = [beside(pos)];
    for (const m of witness) {
      pos = [pos[0] + STEP[m][0], pos[1] + STEP[m][1]];
      pts.push(beside(pos));
    }
    svg.append(svgEl("polyline", {
      points: pts.map((p) => p.join(",")).join(" "), fill: "none", stroke: "#1b5e20",
      "stroke-width": Math.max(1.5, size / 12), "stroke-dasharray": `${size / 5} ${size / 6}`,
      "stroke-linejoin": "round", opacity: 0.85, class: "witness",
    }));
  }
  if (path.length > 0) {
    const robot = centre(path[path.length - 1]);
    svg.append(svgEl("circle", {
      cx: robot[0], cy: robot[1], r: Math.max(3, size * 0.3), fill: "#ef6c00",
      stroke: "#fff", "stroke-width": 2, class: "robot",
    }));
  }
  target.replaceChildren(svg);
}

// ---------- the polygon editor's grid ----------

/**
 * Draws the polygon editor's grid: `free` is a set of "column,row" counted from the top-left,
 * `start` a [column, row] or null. Every cell is a `rect` with `data-cell="column,row"`; a
 * mouse press on it calls `onMouseDown(event, column, row, free)` and the mouse entering it
 * `onMouseOver(event, column, row)`; what those paint is the editor's business.
 */
export function drawEditorGrid(target, { width, height, free, start }, { onMouseDown, onMouseOver }) {
  const size = Math.max(10, Math.min(26, Math.floor(250 / Math.max(width, height))));
  const W = width * size, H = height * size;
  const svg = svgEl("svg", { width: W, height: H, viewBox: `0 0 ${W} ${H}`, class: "grid" });
  for (let r = 0; r < height; r++) {
    for (let c = 0; c < width; c++) {
      const isFree = free.has(`${c},${r}`);
      const isStart = start && start[0] === c && start[1] === r;
      const cell = svgEl("rect", {
        x: c * size + 0.5, y: r * size + 0.5, width: size - 1, height: size - 1,
        fill: isStart ? "#a5d6a7" : isFree ? "#ffffff" : "#37474f", stroke: "#c5ccd8",
        "data-cell": `${c},${r}`, class: "ed-cell",
      });
      cell.addEventListener("mousedown", (e) => onMouseDown(e, c, r, isFree));
      cell.addEventListener("mouseover", (e) => onMouseOver(e, c, r));
      svg.append(cell);
    }
  }
  target.replaceChildren(svg);
}

// ---------- a line or rays game ----------

/** Position on a symmetric logarithmic scale: 0 in the middle, ±1 one unit out. */
function symlog(x) {
  return Math.sign(x) * Math.log2(1 + Math.abs(x));
}

/**
 * Draws a line game: the nominal turn points (what was commanded) as excursions, one row per
 * command, and once ended the executed path and the target from the certificate.
 */
export function drawLine(target, { points, result, horizon }) {
  const certificate = result && result.certificate;
  const shown = certificate ? executedTurns(certificate) : points;
  const reach = Math.max(4, ...shown.map((p) => Math.abs(p)), horizon ? Math.min(horizon, 4) : 0);
  const span = symlog(reach) * 1.08;
  const W = 680, rowH = 22, top = 44, left = 30, right = 30;
  const rows = Math.max(shown.length, 1);
  const H = top + rows * rowH + 50;
  const X = (v) => left + ((symlog(v) + span) / (2 * span)) * (W - left - right);
  const svg = svgEl("svg", { width: W, height: H, viewBox: `0 0 ${W} ${H}`, class: "line" });
  svg.append(svgEl("rect", { width: W, height: H, fill: "#ffffff" }));
  // Axis ticks at powers of two each side.
  for (let e = 0; 2 ** e <= reach * 1.01; e += e < 4 ? 1 : 2) {
    for (const s of [-1, 1]) {
      const x = X(s * 2 ** e);
      svg.append(svgEl("line", { x1: x, y1: top - 8, x2: x, y2: H - 30, stroke: "#eef0f3" }));
      const t = svgEl("text", { x, y: top - 14, "text-anchor": "middle", "font-size": 10, fill: "#5b6475" });
      t.textContent = `${s < 0 ? "−" : ""}${2 ** e}`;
      svg.append(t);
    }
  }
  svg.append(svgEl("line", { x1: X(0), y1: top - 10, x2: X(0), y2: H - 30, stroke: "#2e7d32", "stroke-width": 2 }));
  const zero = svgEl("text", { x: X(0), y: top - 26, "text-anchor": "middle", "font-size": 11, "font-weight": "bold", fill: "#2e7d32" });
  zero.textContent = "start 0";
  svg.append(zero);
  // The excursions: from each turn point to the next, one row down per command.
  const turns = [0, ...shown];
  for (let i = 1; i < turns.length; i++) {
    const y = top + (i - 0.5) * rowH;
    const colour = ramp(turns.length <= 2 ? 1 : (i - 1) / (turns.length - 2));
    if (i > 1) {
      svg.append(svgEl("line", { x1: X(turns[i - 1]), y1: y - rowH, x2: X(turns[i - 1]), y2: y, stroke: colour, "stroke-width": 1.5, opacity: 0.6 }));
    }
    svg.append(svgEl("line", { x1: X(turns[i - 1]), y1: y, x2: X(turns[i]), y2: y, stroke: colour, "stroke-width": 3, "stroke-linecap": "round" }));
    svg.append(svgEl("circle", { cx: X(turns[i]), cy: y, r: 3.5, fill: colour }));
    const label = svgEl("text", {
      x: X(turns[i]) + (turns[i] >= turns[i - 1] ? 7 : -7), y: y + 4, "font-size": 10.5,
      "text-anchor": turns[i] >= turns[i - 1] ? "start" : "end", fill: "#1d2330",
    });
    label.textContent = Number.isInteger(turns[i]) ? turns[i] : turns[i].toFixed(3);
    svg.append(label);
  }
  if (certificate && certificate.target) {
    const t = certificate.target;
    const d = toFloat(t.distance) * (t.side === "-" ? -1 : 1);
    const x = X(d);
    svg.append(svgEl("line", { x1: x, y1: top - 6, x2: x, y2: H - 30, stroke: "#c62828", "stroke-width": 2, "stroke-dasharray": "5 3" }));
    const label = svgEl("text", { x, y: H - 14, "text-anchor": "middle", "font-size": 12, "font-weight": "bold", fill: "#c62828" });
    label.textContent = `door at ${t.side === "-" ? "−" : "+"}${t.distance}${t.kind === "limit" ? " (just beyond)" : ""}`;
    svg.append(label);
  }
  target.replaceChildren(svg);
}

/**
 * Where the searcher really turned: each command walks its executed length (the certificate's
 * `executed`, chosen by the adversary) toward where it was sent; the last one ends at the door.
 */
function executedTurns(certificate) {
  const executed = certificate.executed || [];
  const t = certificate.target;
  let nominalAt = 0, at = 0;
  return certificate.commands.map((c, i) => {
    let dir;
    if ("goto" in c) {
      const g = toFloat(c.goto);
      dir = Math.sign(g - nominalAt);
      nominalAt = g;
    } else {
      dir = c.dir === "-" ? -1 : 1;
      nominalAt += dir * toFloat(c.length);
    }
    if (i < executed.length) at += dir * toFloat(executed[i]);
    else if (t) at = toFloat(t.distance) * (t.side === "-" ? -1 : 1);
    return at;
  });
}

/**
 * Draws a rays game: one spoke per ray (`m` rays), the excursions along it (`points`, each
 * {ray, depth}), and once ended the target from the certificate of `result`.
 */
export function drawRays(target, points, result, m) {
  const W = 520, H = 520, c = W / 2, R = 220;
  const svg = svgEl("svg", { width: W, height: H, viewBox: `0 0 ${W} ${H}` });
  svg.append(svgEl("rect", { width: W, height: H, fill: "#fff" }));
  const reach = Math.max(4, ...points.map((p) => p.depth));
  const r = (d) => (Math.log2(1 + d) / Math.log2(1 + reach)) * R;
  for (let j = 0; j < m; j++) {
    const a = (2 * Math.PI * j) / m - Math.PI / 2;
    svg.append(svgEl("line", { x1: c, y1: c, x2: c + R * Math.cos(a), y2: c + R * Math.sin(a), stroke: "#dde1e8", "stroke-width": 2 }));
    const t = svgEl("text", { x: c + (R + 16) * Math.cos(a), y: c + (R + 16) * Math.sin(a) + 4, "text-anchor": "middle", "font-size": 12 });
    t.textContent = `ray ${j}`;
    svg.append(t);
  }
  points.forEach((p, i) => {
    const a = (2 * Math.PI * p.ray) / m - Math.PI / 2 + (i % 5 - 2) * 0.01;
    svg.append(svgEl("line", { x1: c, y1: c, x2: c + r(p.depth) * Math.cos(a), y2: c + r(p.depth) * Math.sin(a), stroke: ramp(points.length < 2 ? 1 : i / (points.length - 1)), "stroke-width": 3, "stroke-linecap": "round" }));
  });
  const t = result && result.certificate && result.certificate.target;
  if (t) {
    const a = (2 * Math.PI * t.ray) / m - Math.PI / 2;
    svg.append(svgEl("circle", { cx: c + r(toFloat(t.distance)) * Math.cos(a), cy: c + r(toFloat(t.distance)) * Math.sin(a), r: 7, fill: "#c62828" }));
  }
  svg.append(svgEl("circle", { cx: c, cy: c, r: 5, fill: "#2e7d32" }));
  target.replaceChildren(svg);
}
