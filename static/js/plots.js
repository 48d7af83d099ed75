// Live plots: one uPlot chart per entry of `hello.lesson.plots`.
//
// Each frame brings only the samples that are new since the previous frame, so
// we append them to a rolling window (the last WINDOW_S seconds of simulated
// time) and redraw at most once per animation frame, however many frames
// arrived in between. With several runs, every run gets its own series in the
// run's colour, so PD, standard NN and augmented NN overlay on the same axes.

import uPlot from "/vendor/uplot/uPlot.esm.js";

const WINDOW_S = 10;
const PLOT_HEIGHT = 200;
// Columns of one run on one plot differ by dash pattern; runs differ by colour.
const DASHES = [[], [7, 4], [2, 3], [10, 3, 2, 3], [14, 4], [4, 2, 4, 2, 1, 2]];

// "q[1]" -> {name: "q", col: 1}; "e" -> {name: "e", col: null} (all columns).
export function parseSignalSpec(spec) {
  const m = /^(.+)\[(\d+)\]$/.exec(spec);
  return m ? { name: m[1], col: Number(m[2]) } : { name: spec, col: null };
}

export function cssColour(c, fallback = "#444") {
  if (Array.isArray(c)) {
    const [r, g, b] = c.map((v) => Math.round(v <= 1 ? v * 255 : v));
    return `rgb(${r}, ${g}, ${b})`;
  }
  return typeof c === "string" && c ? c : fallback;
}

// "e joint 1" for a column of a vector signal; a scalar's own label ("||W1||") alone.
function columnLabel(name, info, col) {
  const label = info?.labels?.[col];
  const width = info?.width ?? 1;
  if (!label) return width > 1 ? `${name}[${col}]` : name;
  if (width === 1 || String(label).includes(name)) return String(label);
  return `${name} ${label}`;
}

// A frame's samples for one signal are column-major ([[col0...], [col1...]]).
// Accept the transposed (row-major) layout too, rather than drawing garbage.
function columnOf(block, col, width, nt) {
  if (!Array.isArray(block)) return null;
  if (block.length === width && Array.isArray(block[0]) && block[0].length === nt) {
    return block[col];
  }
  if (block.length === nt && Array.isArray(block[0])) return block.map((row) => row[col]);
  if (width === 1 && block.length === nt && !Array.isArray(block[0])) return block;
  return block[col] ?? null;
}

class LivePlot {
  constructor(container, spec, hello) {
    this.spec = spec;
    this.series = []; // {run, signal, col, width}, in the order of the uPlot series
    const runNames = new Set(spec.runs?.length ? spec.runs : hello.runs.map((r) => r.name));
    const runs = hello.runs.filter((r) => runNames.has(r.name));
    const manyRuns = runs.length > 1;

    // The plotted columns, each with its own dash pattern, the same for every run:
    // the colour says which run, the dash says which signal/joint.
    const columns = [];
    for (const s of spec.signals) {
      const { name, col } = parseSignalSpec(s);
      const info = hello.signals?.[name];
      if (!info) {
        console.warn(`adaptlab: plot ${spec.id} asks for unknown signal ${name}`);
        continue;
      }
      const width = info.width ?? 1;
      for (const c of col === null ? [...Array(width).keys()] : [col]) {
        columns.push({ name, col: c, width, info, label: columnLabel(name, info, c), dash: DASHES[columns.length % DASHES.length] });
      }
    }

    const uSeries = [{ label: "t [s]" }];
    for (const run of runs) {
      for (const column of columns) {
        // hello.signals[name].runs says which runs have this signal (a PD run has no f_hat).
        if (Array.isArray(column.info.runs) && !column.info.runs.includes(run.name)) continue;
        this.series.push({ run: run.name, signal: column.name, col: column.col, width: column.width });
        uSeries.push({
          label: manyRuns ? `${run.label ?? run.name}: ${column.label}` : column.label,
          stroke: cssColour(run.color),
          // Ghost runs are see-through in 3D; on a plot they only get a thinner line,
          // a faded curve would be hard to compare.
          width: run.ghost ? 1.25 : 1.75,
          dash: column.dash,
          spanGaps: false,
        });
      }
    }
    this.columns = columns;

    this.box = document.createElement("figure");
    this.box.className = "plot";
    this.box.dataset.testid = `plot-${spec.id}`;
    this.box.setAttribute("aria-label", spec.title ?? spec.id);
    const caption = document.createElement("figcaption");
    caption.textContent = spec.unit ? `${spec.title ?? spec.id} [${spec.unit}]` : spec.title ?? spec.id;
    this.box.append(caption);
    const chartBox = document.createElement("div");
    this.box.append(chartBox, this.makeKey(columns));
    container.append(this.box);

    this.clear();
    this.chart = new uPlot(
      {
        width: Math.max(chartBox.clientWidth, 200),
        height: PLOT_HEIGHT,
        series: uSeries,
        scales: {
          // Follow the newest sample, always showing a full window.
          x: { time: false, range: (u, min, max) => [Math.max(0, max - WINDOW_S), Math.max(max, WINDOW_S)] },
        },
        axes: [
          { label: "t [s]", labelSize: 20, size: 36 },
          { label: spec.unit ?? "", labelSize: 20, size: 60 },
        ],
        // One compact key per plot (below) instead of uPlot's run x signal legend.
        legend: { show: false },
        cursor: { drag: { x: false, y: false } },
      },
      this.data,
      chartBox,
    );
    this.resizer = new ResizeObserver(() => {
      const w = chartBox.clientWidth;
      if (w > 0 && w !== this.chart.width) this.chart.setSize({ width: w, height: PLOT_HEIGHT });
    });
    this.resizer.observe(chartBox);
  }

  // The line style of each plotted signal/joint, drawn in neutral ink.
  makeKey(columns) {
    const key = document.createElement("ul");
    key.className = "plot-key";
    for (const column of columns) {
      const li = document.createElement("li");
      li.innerHTML = `<svg width="28" height="8" aria-hidden="true"><line x1="1" y1="4" x2="27" y2="4" stroke="currentColor" stroke-width="2" stroke-dasharray="${column.dash.join(" ")}"/></svg>`;
      li.append(document.createTextNode(column.label));
      key.append(li);
    }
    return key;
  }

  clear() {
    this.data = [[], ...this.series.map(() => [])];
    this.dirty = true;
  }

  append(samples, ts) {
    const nt = ts.length;
    this.data[0].push(...ts);
    this.series.forEach((s, i) => {
      const column = columnOf(samples[s.run]?.[s.signal], s.col, s.width, nt);
      const out = this.data[i + 1];
      for (let j = 0; j < nt; j++) {
        const v = column?.[j];
        out.push(typeof v === "number" && Number.isFinite(v) ? v : null);
      }
    });
    // Drop what has scrolled out of the window (keep one point before it so
    // the curve reaches the left edge).
    const xs = this.data[0];
    const tMin = xs[xs.length - 1] - WINDOW_S;
    let cut = 0;
    while (cut + 1 < xs.length && xs[cut + 1] < tMin) cut++;
    if (cut > 0) for (const arr of this.data) arr.splice(0, cut);
    this.dirty = true;
  }

  redraw() {
    if (!this.dirty) return;
    this.dirty = false;
    this.chart.setData(this.data);
  }

  destroy() {
    this.resizer.disconnect();
    this.chart.destroy();
    this.box.remove();
  }
}

export class PlotPanel {
  constructor(container, legend) {
    this.container = container;
    this.legend = legend;
    this.plots = [];
    this.lastT = -Infinity;
    this.rafPending = false;
  }

  // Rebuild every plot from a `hello` (first connection or reconnect).
  build(hello) {
    for (const p of this.plots) p.destroy();
    this.plots = (hello.lesson.plots ?? []).map((spec) => new LivePlot(this.container, spec, hello));
    this.lastT = -Infinity;
    this.buildLegend(hello.runs ?? []);
  }

  buildLegend(runs) {
    this.legend.replaceChildren();
    for (const run of runs) {
      const item = document.createElement("li");
      item.dataset.run = run.name;
      const swatch = document.createElement("span");
      swatch.className = "swatch";
      swatch.style.background = cssColour(run.color);
      item.append(swatch, document.createTextNode(run.label ?? run.name));
      if (run.ghost) {
        const note = document.createElement("span");
        note.className = "muted";
        note.textContent = "(ghost in 3D)";
        item.append(note);
      }
      this.legend.append(item);
    }
  }

  clear() {
    for (const p of this.plots) p.clear();
    this.lastT = -Infinity;
    this.scheduleRedraw();
  }

  // `samples` of one frame: {t: [...], run: {signal: [[col0...], ...]}}.
  append(samples) {
    const ts = samples?.t;
    if (!Array.isArray(ts) || ts.length === 0) return 0;
    // Time going backwards means the session was reset (by us or elsewhere).
    if (ts[0] < this.lastT - 1e-9) for (const p of this.plots) p.clear();
    this.lastT = ts[ts.length - 1];
    for (const p of this.plots) p.append(samples, ts);
    this.scheduleRedraw();
    return ts.length;
  }

  scheduleRedraw() {
    if (this.rafPending) return;
    this.rafPending = true;
    requestAnimationFrame(() => {
      this.rafPending = false;
      for (const p of this.plots) p.redraw();
    });
  }

  // For tests and debugging: the newest value of each series of a plot.
  latest(plotId) {
    const p = this.plots.find((q) => q.spec.id === plotId);
    if (!p) return null;
    return p.data.slice(1).map((arr) => (arr.length ? arr[arr.length - 1] : null));
  }
}
