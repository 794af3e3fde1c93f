// The Workbench section: the polygon editor (cells painted by mouse, rows and .map files in
// and out, or filled from grid/random@1), watching a bundled strategy play the edited polygon
// or a grid adversary step by step, playing it by hand, comparing strategies on it, and
// hunting the strategy's worst polygon on the server (its best so far drawn live, the result
// loaded into the editor). Owns the editor's polygon, the watched game and the polled hunt.
import { $, el, showError } from "./dom.js";
import { createHouseGame, createHunt, fetchGame, fetchHunt, fetchReplayBody, gamePictureUrl, waitForResult } from "./api.js";
import { STEP, polygonCells, ratioLong, ratioText } from "./protocol.js";
import { drawEditorGrid, drawGrid } from "./draw.js";
import { gridResultFacts } from "./results.js";
import { adversariesOfFamily, findAdversary, playByHand } from "./play.js";
import { openReplay } from "./replay.js";

/** The polygon the editor starts with. */
const FIRST_POLYGON = ["##########", "#S......##", "#.##.....#", "#.#......#", "#...##...#", "#........#", "##########"];

/**
 * The edited polygon: its size, its free cells ("column,row" from the top-left) and start,
 * whether the next click places the start, and what a drag paints (true free, false blocked,
 * null when no button is held).
 */
const editor = { width: 10, height: 7, free: new Set(), start: null, startMode: false, paint: null };

/** The game being watched, as far as the polls have seen it, and the stepper over it. */
const watch = { id: null, path: [[0, 0]], known: new Map(), cursor: 0, done: false, result: null, playing: true, timer: null, poll: null };

/**
 * The hunt this page started and polls: its id, the rows of the polygon last drawn, the rows
 * of its result once ended (what "Load into the editor" loads), and the poll timer.
 */
const hunt = { id: null, drawn: null, rows: null, poll: null };

/** How often a running hunt is polled, and how long to wait after a poll fails on the way. */
const HUNT_POLL_MS = 500;
const HUNT_RETRY_MS = 2000;

/** The most cells of the box an exact hunt takes, and a size above which it may hit the server's time limit. */
const EXACT_MAX_CELLS = 49;
const EXACT_SLOW_CELLS = 25;

// ---------- the editor ----------

/** The editor's polygon as rows from the top (`.` free, `#` blocked, `S` the start). */
function editorRows() {
  const rows = [];
  for (let r = 0; r < editor.height; r++) {
    let line = "";
    for (let c = 0; c < editor.width; c++) {
      const k = `${c},${r}`;
      line += editor.start && editor.start[0] === c && editor.start[1] === r ? "S" : editor.free.has(k) ? "." : "#";
    }
    rows.push(line);
  }
  return rows;
}

/** Loads rows (`.`, `G`, `S` free, anything else blocked; `S` the start) into the editor. */
function loadRows(rows) {
  const lines = rows.map((l) => l.replace(/\s+$/, "")).filter((l) => l.length > 0);
  if (lines.length === 0) throw new Error("no rows");
  editor.height = lines.length;
  editor.width = Math.max(...lines.map((l) => l.length));
  if (editor.width > 64 || editor.height > 64) throw new Error("the editor takes at most 64 x 64 cells");
  editor.free = new Set();
  editor.start = null;
  lines.forEach((line, r) => [...line].forEach((ch, c) => {
    if (ch === "." || ch === "G" || ch === "S") editor.free.add(`${c},${r}`);
    if (ch === "S") editor.start = [c, r];
  }));
  $("#ed-width").value = editor.width;
  $("#ed-height").value = editor.height;
  drawEditor();
}

function toggleCell(c, r, free) {
  const k = `${c},${r}`;
  if (editor.startMode) {
    editor.free.add(k);
    editor.start = [c, r];
    editor.startMode = false;
    $("#ed-start-mode").setAttribute("aria-pressed", "false");
  } else if (free) {
    editor.free.add(k);
  } else {
    editor.free.delete(k);
    if (editor.start && editor.start[0] === c && editor.start[1] === r) editor.start = null;
  }
  drawEditor();
}

/** How the mouse paints the editor's cells: a press toggles one, a drag paints the same. */
const editorCellHandlers = {
  onMouseDown(e, c, r, free) {
    e.preventDefault();
    editor.paint = editor.startMode ? true : !free;
    toggleCell(c, r, editor.paint);
  },
  onMouseOver(e, c, r) {
    if (editor.paint !== null && (e.buttons & 1) && !editor.startMode) toggleCell(c, r, editor.paint);
  },
};

function drawEditor() {
  drawEditorGrid($("#editor"), editor, editorCellHandlers);
  $("#ed-info").textContent = `${editor.free.size} free cells${editor.start ? `, start at column ${editor.start[0]}, row ${editor.start[1]}` : ", no start yet"}`;
  const map = `type octile\nheight ${editor.height}\nwidth ${editor.width}\nmap\n${editorRows().map((l) => l.replaceAll("#", "@")).join("\n")}\n`;
  $("#ed-map-download").href = URL.createObjectURL(new Blob([map], { type: "text/plain" }));
  showHuntBox();
}

// ---------- what to play on ----------

/** What the workbench plays on: the editor's polygon or an adversary, with its parameters. */
function workbenchSource() {
  const id = $("#wb-source").value;
  if (id === "editor") {
    if (!editor.start) throw new Error("place the start first (the start button, then a click)");
    return { adversary: "grid/map@1", params: { rows: editorRows() } };
  }
  const raw = $("#wb-params").value.trim();
  let params = {};
  if (raw) {
    try { params = JSON.parse(raw); } catch (_) { throw new Error("the parameters are a JSON object, e.g. {\"blocks\": 2}"); }
  }
  return { adversary: id, params };
}

/** Offers the edited polygon and every grid adversary to play on (once the catalogue is loaded). */
export function fillWorkbenchSources() {
  const grid = adversariesOfFamily("grid");
  $("#wb-source").replaceChildren(el("option", { value: "editor" }, "the edited polygon"),
    ...grid.map((a) => el("option", { value: a.id }, a.id)));
  $("#wb-source").addEventListener("change", () => {
    const a = findAdversary($("#wb-source").value);
    $("#wb-params").value = a ? JSON.stringify(a.defaults) : "";
    $("#wb-params").disabled = !a;
  });
  $("#wb-params").disabled = true;
}

// ---------- watching a strategy ----------

function drawWatch() {
  const k = watch.cursor;
  const shown = watch.path.slice(0, k + 1);
  const visited = new Set(shown.map((p) => `${p[0]},${p[1]}`));
  const cells = new Map();
  for (const [x, y] of shown) {
    for (const [dx, dy] of [[0, 0], [0, 1], [1, 0], [0, -1], [-1, 0]]) {
      const key = `${x + dx},${y + dy}`;
      if (watch.known.has(key)) cells.set(key, watch.known.get(key));
    }
  }
  const atEnd = watch.done && k === watch.path.length - 1;
  if (atEnd && watch.result) {
    for (const [key, free] of polygonCells(watch.result.polygon)) if (!free && cells.has(key)) cells.set(key, false);
  }
  drawGrid($("#wb-board"), { cells, visited, path: shown, witness: atEnd && watch.result ? watch.result.opt.witness : null });
  $("#wb-position").textContent = `step ${k} of ${watch.path.length - 1}${watch.done ? "" : " so far"}`;
  if (atEnd && watch.result) {
    const dl = $("#wb-result");
    dl.replaceChildren();
    gridResultFacts(dl, watch.result);
    for (const node of dl.querySelectorAll("[id]")) node.id = `wb-${node.id}`;
    $("#watch-status").textContent = watch.result.status;
    $("#watch-status").className = `pill ${watch.result.status}`;
  }
}

async function pollWatch(id) {
  try {
    const snap = await fetchGame(id);
    const lines = String(await fetchReplayBody(id)).split("\n").filter(Boolean).map((l) => JSON.parse(l));
    if (watch.id !== id) return;
    for (const r of snap.known || []) watch.known.set(`${r.cell[0]},${r.cell[1]}`, r.free);
    let pos = [0, 0];
    const path = [pos];
    for (const line of lines) {
      if (typeof line.moves !== "string") continue;
      for (const m of line.moves.slice(0, line.applied)) {
        pos = [pos[0] + STEP[m][0], pos[1] + STEP[m][1]];
        path.push(pos);
      }
    }
    watch.path = path;
    const last = lines[lines.length - 1];
    if (last && last.result) {
      watch.result = last.result;
      watch.done = true;
    }
    $("#wb-picture").src = gamePictureUrl(id, snap.seq);
    $("#wb-picture-box").hidden = false;
  } catch (e) {
    showError($("#wb-error"), e.message);
  }
  if (watch.id === id && !watch.done) watch.poll = setTimeout(() => pollWatch(id), 150);
}

function tickWatch() {
  clearTimeout(watch.timer);
  if (!watch.id) return;
  if (watch.playing && watch.cursor < watch.path.length - 1) {
    watch.cursor += 1;
    drawWatch();
  } else if (watch.done && watch.cursor === watch.path.length - 1) {
    drawWatch();
    return;
  }
  const ms = Math.max(0, Number($("#wb-speed").value) || 0);
  watch.timer = setTimeout(tickWatch, ms);
}

async function startWatching() {
  showError($("#wb-error"), "");
  let source;
  try { source = workbenchSource(); } catch (e) { showError($("#wb-error"), e.message); return; }
  const strategy = $("#wb-strategy").value;
  let created;
  try { created = await createHouseGame(source.adversary, source.params, strategy); } catch (e) { showError($("#wb-error"), e.message); return; }
  clearTimeout(watch.poll);
  clearTimeout(watch.timer);
  Object.assign(watch, { id: created.id, path: [[0, 0]], known: new Map(), cursor: 0, done: false, result: null, playing: true });
  for (const r of created.observation.revealed || []) watch.known.set(`${r.cell[0]},${r.cell[1]}`, r.free);
  $("#watch-title").textContent = `${strategy} on ${created.adversary}`;
  $("#watch-title").dataset.game = created.id;
  $("#watch-status").textContent = "running";
  $("#watch-status").className = "pill running";
  $("#wb-result").replaceChildren();
  drawWatch();
  pollWatch(created.id);
  tickWatch();
}

// ---------- comparing strategies ----------

async function compareStrategies() {
  showError($("#cmp-error"), "");
  let source;
  try { source = workbenchSource(); } catch (e) { showError($("#cmp-error"), e.message); return; }
  const strategies = [...document.querySelectorAll("#cmp-strategies input:checked")].map((i) => i.value);
  if (strategies.length === 0) { showError($("#cmp-error"), "check at least one strategy"); return; }
  const seed = Math.floor(Math.random() * 2 ** 31);
  const body = $("#cmp-table tbody");
  body.replaceChildren(el("tr", {}, el("th", {}, "strategy"), el("th", { class: "num" }, "steps"),
    el("th", { class: "num" }, "OPT"), el("th", { class: "num" }, "ratio"), el("th", {}, "game")));
  try {
    const results = await Promise.all(strategies.map(async (s) => {
      const created = await createHouseGame(source.adversary, source.params, s, seed);
      return [s, created.id, await waitForResult(created.id)];
    }));
    for (const [s, id, r] of results) {
      body.append(el("tr", { "data-strategy": s, "data-game": id },
        el("td", {}, s), el("td", { class: "num" }, r.steps), el("td", { class: "num" }, `${r.opt.length}${r.opt.exact ? "" : "+"}`),
        el("td", { class: "num ratio" }, r.opt.exact || !r.ratio ? ratioText(r.ratio) : `≥ ${ratioText(r.ratio)}`),
        el("td", {}, el("a", { href: "#", onclick: (e) => { e.preventDefault(); openReplay(id); } }, "replay"))));
    }
  } catch (e) {
    showError($("#cmp-error"), e.message);
  }
}

// ---------- hunting the strategy's worst polygon ----------

/** `k` things, as "1 row" or "5 rows". */
function count(k, thing) {
  return `${k} ${thing}${k === 1 ? "" : "s"}`;
}

/**
 * The box an exact hunt searches: the editor's grid inside its one-cell wall, as {rows, cols}
 * (the hunt draws its polygons inside such a wall, so a result loaded into the editor gives
 * back its box), or {why} when that box is not one the exact hunt takes.
 */
function huntBox() {
  const rows = editor.height - 2, cols = editor.width - 2;
  const grid = `the editor's grid (${editor.width} wide, ${editor.height} high)`;
  if (rows < 1 || cols < 1 || rows * cols < 2) return { why: `${grid} holds no box of 2 cells or more inside its wall` };
  if (rows * cols > EXACT_MAX_CELLS) {
    return { why: `exact takes a box of at most ${EXACT_MAX_CELLS} cells, and ${grid} leaves a box of ${count(rows, "row")} × ${count(cols, "column")} (${rows * cols} cells) inside its wall (make a smaller grid to use it)` };
  }
  return { box: { rows, cols } };
}

/** Offers the exact method only when the editor's size gives a box it takes, and says which box. */
function showHuntBox() {
  const { box, why } = huntBox();
  const method = $("#hunt-method");
  method.querySelector('option[value="exact"]').disabled = !box;
  if (!box && method.value === "exact") method.value = "local";
  const exact = method.value === "exact";
  $("#hunt-cells").disabled = exact;
  $("#hunt-games").disabled = exact;
  let note;
  if (!box) {
    note = `exact is off: ${why}.`;
  } else {
    note = `exact plays every polygon of a box of ${count(box.rows, "row")} × ${count(box.cols, "column")} (the editor's grid inside its wall) and proves the worst; cells and games do not apply.`;
    if (box.rows * box.cols > EXACT_SLOW_CELLS) note += ` A box of more than ${EXACT_SLOW_CELLS} cells may reach the server's time limit and stop unproven.`;
  }
  $("#hunt-box-note").textContent = note;
}

/** The whole number in the input `sel` (undefined when empty: the server's default), or an Error naming `name`. */
function huntNumber(sel, name) {
  const raw = $(sel).value.trim();
  if (raw === "") return undefined;
  if (!/^\d+$/.test(raw)) throw new Error(`${name} is a whole number, not "${raw}"`);
  return Number(raw);
}

/** What a refused hunt says: the server's title and detail and, for too many hunts, when to retry. */
function huntErrorText(e) {
  if (!e.problem || e.problem.code !== "too_many_hunts") return e.message;
  const after = e.retryAfter ? e.retryAfter.trim() : "";
  let when = "later";
  if (/^\d+$/.test(after)) {
    when = `in ${after} s (at ${new Date(Date.now() + Number(after) * 1000).toLocaleTimeString()})`;
  } else if (after && !Number.isNaN(Date.parse(after))) {
    when = `at ${new Date(after).toLocaleTimeString()}`;
  }
  return `${e.message}. Try again ${when}.`;
}

/** The cells of polygon `rows` (`#` blocked, `S` the start) as drawGrid takes them: "x,y", y north, the start at 0,0. */
function rowsCells(rows) {
  const r = Math.max(0, rows.findIndex((l) => l.includes("S")));
  const c = Math.max(0, rows[r].indexOf("S"));
  return polygonCells({ rows, origin: [-c, -(rows.length - 1 - r)] });
}

/** Draws the hunt's polygon `rows` (only when they changed since the last drawing). */
function drawHuntPolygon(rows) {
  const key = rows.join("\n");
  if (hunt.drawn === key) return;
  hunt.drawn = key;
  const board = $("#hunt-board");
  drawGrid(board, { cells: rowsCells(rows), visited: new Set(), path: [], witness: null });
  board.dataset.rows = key;
}

/** A scored polygon in a few words: its exact ratio (and value), steps, OPT and cells. */
function huntPolygonText(polygon) {
  return `${ratioLong(polygon.ratio)} (${polygon.steps} steps, OPT ${polygon.opt}, ${polygon.cells} cells)`;
}

/**
 * The hunt's progress as a line: how far (games, or polygons of the box), how long, and its
 * worst so far, or once ended its result (the local search shrinks the search's worst at the
 * end, which keeps its ratio or raises it, so the two can differ).
 */
function huntProgressText(view) {
  const { spec, progress: p, best, result } = view;
  const parts = [spec.method === "exact"
    ? `${p.games} polygons of the ${spec.box.rows} × ${spec.box.cols} box played (${p.nodes} nodes)`
    : `${p.games} / ${spec.games} games`];
  parts.push(`${(p.elapsed_ms / 1000).toFixed(1)} s`);
  if (result) {
    parts.push(`worst ${huntPolygonText(result.worst)}`);
    if (spec.method === "local" && best && best.rows.join("\n") !== result.worst.rows.join("\n")) {
      parts.push(`shrunk from the search's worst, ${ratioText(best.ratio)} on ${best.cells} cells`);
    }
  } else {
    parts.push(best ? `worst so far ${huntPolygonText(best)}` : "no polygon scored yet");
  }
  return `${spec.strategy}, ${spec.family}, ${spec.method}: ${parts.join(" · ")}`;
}

/** The facts of an ended hunt's result, in `#hunt-result`, and the button that loads it. */
function showHuntResult(view) {
  const { worst, proven_worst: proven, game } = view.result;
  const dl = $("#hunt-result");
  const add = (label, value, attrs = {}) => dl.append(el("dt", {}, label), el("dd", attrs, value));
  dl.replaceChildren();
  add("worst ratio", ratioText(worst.ratio), { id: "hunt-ratio", class: "big" });
  add("≈", Number(worst.ratio.value).toFixed(6));
  add("steps", worst.steps, { id: "hunt-steps" });
  add("OPT", worst.opt, { id: "hunt-opt" });
  add("cells", worst.cells, { id: "hunt-cells-found" });
  if (proven !== undefined) {
    const box = `${view.spec.box.rows} × ${view.spec.box.cols}`;
    add("proven worst of the box", proven ? `yes: no polygon of the ${box} box does worse` : `no: not all of the ${box} box was searched`, {
      id: "hunt-proven", class: proven ? "exact-yes" : "exact-no",
    });
  }
  if (view.status === "stopped") add("stopped", "at the server's time limit: the worst found until then");
  add("replay game", game
    ? el("span", {}, el("a", { href: gamePictureUrl(game), target: "_blank", id: "hunt-picture" }, "picture"), " · ",
      el("a", { href: "#", onclick: (e) => { e.preventDefault(); openReplay(game); } }, "replay"))
    : "none (the server could not start it)", { id: "hunt-game" });
  hunt.rows = worst.rows;
  $("#hunt-load").hidden = false;
}

/** Shows a hunt as the server last answered: status, progress, polygon, and once ended its result. */
function showHunt(view) {
  $("#hunt-status").textContent = view.status;
  $("#hunt-status").className = `pill ${view.status}`;
  $("#hunt-progress").textContent = huntProgressText(view);
  const shown = view.result ? view.result.worst : view.best;
  if (shown) drawHuntPolygon(shown.rows);
  if (view.status === "failed") showError($("#hunt-error"), `The hunt failed: ${view.error || "the server gave no reason"}`);
  if (view.result) showHuntResult(view);
}

async function pollHunt(id) {
  let view;
  try {
    view = await fetchHunt(id);
  } catch (e) {
    if (hunt.id !== id) return;
    showError($("#hunt-error"), e.message);
    // The server refused (the hunt is gone): stop; the network or the server failed: try again.
    if (e.problem && e.problem.status >= 400 && e.problem.status < 500) {
      $("#hunt-start").disabled = false;
    } else {
      hunt.poll = setTimeout(() => pollHunt(id), HUNT_RETRY_MS);
    }
    return;
  }
  if (hunt.id !== id) return;
  showError($("#hunt-error"), "");
  showHunt(view);
  if (view.status === "running") hunt.poll = setTimeout(() => pollHunt(id), HUNT_POLL_MS);
  else $("#hunt-start").disabled = false;
}

async function startHunt() {
  showError($("#hunt-error"), "");
  const method = $("#hunt-method").value;
  const spec = { strategy: $("#wb-strategy").value, family: $("#hunt-family").value, method };
  try {
    spec.seed = huntNumber("#hunt-seed", "seed");
    if (method === "exact") {
      const { box, why } = huntBox();
      if (!box) throw new Error(why);
      spec.box = box;
    } else {
      spec.cells = huntNumber("#hunt-cells", "cells");
      spec.games = huntNumber("#hunt-games", "games");
    }
  } catch (e) {
    showError($("#hunt-error"), e.message);
    return;
  }
  $("#hunt-start").disabled = true;
  let created;
  try {
    created = await createHunt(spec);
  } catch (e) {
    showError($("#hunt-error"), huntErrorText(e));
    $("#hunt-start").disabled = false;
    return;
  }
  clearTimeout(hunt.poll);
  Object.assign(hunt, { id: created.id, drawn: null, rows: null });
  $("#hunt-title").dataset.hunt = created.id;
  $("#hunt-result").replaceChildren();
  $("#hunt-load").hidden = true;
  $("#hunt-board").replaceChildren(el("p", { class: "hint" }, "No polygon scored yet."));
  delete $("#hunt-board").dataset.rows;
  showHunt(created);
  hunt.poll = setTimeout(() => pollHunt(created.id), HUNT_POLL_MS);
}

/** Wires up the Workbench section and draws the first polygon in the editor. */
export function setUpWorkbench() {
  window.addEventListener("mouseup", () => { editor.paint = null; });
  $("#ed-resize").addEventListener("click", () => {
    const w = Number($("#ed-width").value), h = Number($("#ed-height").value);
    if (!(Number.isInteger(w) && Number.isInteger(h) && w >= 1 && h >= 1 && w <= 64 && h <= 64)) {
      showError($("#ed-error"), "width and height are whole numbers from 1 to 64");
      return;
    }
    showError($("#ed-error"), "");
    Object.assign(editor, { width: w, height: h, free: new Set(), start: null });
    drawEditor();
  });
  $("#ed-start-mode").addEventListener("click", () => {
    editor.startMode = !editor.startMode;
    $("#ed-start-mode").setAttribute("aria-pressed", String(editor.startMode));
  });
  $("#ed-export").addEventListener("click", () => { $("#ed-rows").value = editorRows().join("\n"); });
  $("#ed-import").addEventListener("click", () => {
    try { loadRows($("#ed-rows").value.split("\n")); showError($("#ed-error"), ""); } catch (e) { showError($("#ed-error"), `Rows: ${e.message}`); }
  });
  $("#ed-map-file").addEventListener("change", async (ev) => {
    const file = ev.target.files[0];
    if (!file) return;
    const lines = (await file.text()).split(/\r?\n/);
    const at = lines.findIndex((l) => l.trim() === "map");
    try { loadRows(at >= 0 ? lines.slice(at + 1) : lines); showError($("#ed-error"), ""); } catch (e) { showError($("#ed-error"), `${file.name}: ${e.message}`); }
  });
  $("#rnd-fill").addEventListener("click", async () => {
    showError($("#ed-error"), "");
    const params = { cells: Number($("#rnd-cells").value), holes: Number($("#rnd-holes").value), seed: Number($("#rnd-seed").value) };
    try {
      // DFS visits every cell, so its result draws the whole polygon.
      const created = await createHouseGame("grid/random@1", params, "dfs");
      const result = await waitForResult(created.id);
      loadRows(result.polygon.rows);
    } catch (e) {
      showError($("#ed-error"), e.message);
    }
  });
  $("#wb-watch").addEventListener("click", startWatching);
  $("#wb-play").addEventListener("click", () => { watch.playing = true; tickWatch(); });
  $("#wb-pause").addEventListener("click", () => { watch.playing = false; });
  $("#wb-step").addEventListener("click", () => {
    watch.playing = false;
    if (watch.id && watch.cursor < watch.path.length - 1) { watch.cursor += 1; drawWatch(); }
  });
  $("#wb-hand").addEventListener("click", () => {
    let source;
    try { source = workbenchSource(); } catch (e) { showError($("#wb-error"), e.message); return; }
    playByHand(source.adversary, source.params);
  });
  $("#cmp-run").addEventListener("click", compareStrategies);
  const strategyName = () => { $("#hunt-strategy").textContent = $("#wb-strategy").value; };
  $("#wb-strategy").addEventListener("change", strategyName);
  strategyName();
  $("#hunt-method").addEventListener("change", showHuntBox);
  $("#hunt-start").addEventListener("click", startHunt);
  $("#hunt-load").addEventListener("click", () => {
    if (!hunt.rows) return;
    try { loadRows(hunt.rows); showError($("#ed-error"), ""); } catch (e) { showError($("#ed-error"), e.message); }
  });
  loadRows(FIRST_POLYGON);
}
