// mimic studio: line plots in SVG. Several series (runs, variables) on one pair of axes,
// a shaded STP window or zoom range, events as ticks and sliding as bands, drag to zoom,
// double-click to zoom out, a readout of the nearest point, and PNG export. Every style is
// an attribute, so that the exported picture looks as the page does. Plain JavaScript.
"use strict";

const MimicPlot = (() => {
  const NS = "http://www.w3.org/2000/svg";
  const COLOURS = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#7f7f7f", "#bcbd22"];
  const DASHES = ["", "6 3", "2 2", "8 3 2 3"];
  const M = { left: 74, right: 16, top: 28, bottom: 44 };

  function el(name, attrs, parent) {
    const node = document.createElementNS(NS, name);
    for (const [k, v] of Object.entries(attrs || {})) node.setAttribute(k, v);
    if (parent) parent.appendChild(node);
    return node;
  }

  // Round tick values (1, 2, 5 times a power of ten) covering [lo, hi].
  function ticks(lo, hi, count = 6) {
    if (!(hi > lo)) return [lo];
    const raw = (hi - lo) / count;
    const mag = Math.pow(10, Math.floor(Math.log10(raw)));
    const step = [1, 2, 5, 10].map((f) => f * mag).find((s) => s >= raw) || 10 * mag;
    const out = [];
    for (let v = Math.ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) out.push(Math.abs(v) < step * 1e-9 ? 0 : v);
    return out;
  }

  function fmt(v) {
    if (v === 0) return "0";
    const a = Math.abs(v);
    return a >= 1e5 || a < 1e-3 ? v.toExponential(2).replace("e+", "e") : String(Number(v.toPrecision(6)));
  }

  function range(values, pad) {
    let lo = Infinity, hi = -Infinity;
    for (const v of values) if (v !== null && Number.isFinite(v)) { if (v < lo) lo = v; if (v > hi) hi = v; }
    if (!Number.isFinite(lo)) return [0, 1];
    if (lo === hi) { const d = Math.abs(lo) * 0.05 || 1; return [lo - d, hi + d]; }
    const d = (hi - lo) * pad;
    return [lo - d, hi + d];
  }

  // spec: {series: [{x, y, colour, dash, label}], xlabel, ylabel, title, xrange, yrange,
  //        window: [lo, hi] (shown shaded when not clipped to it), events: [{x, colour, label}],
  //        spans: [{x0, x1, colour}], onZoom}
  function draw(svg, spec) {
    while (svg.firstChild) svg.firstChild.remove();
    const W = svg.clientWidth || 720, H = svg.clientHeight || 380;
    svg.setAttribute("viewBox", `0 0 ${W} ${H}`);
    svg.setAttribute("font-family", "DejaVu Sans, Helvetica, Arial, sans-serif");
    svg.setAttribute("font-size", "12");
    el("rect", { x: 0, y: 0, width: W, height: H, fill: "white" }, svg);
    const pw = W - M.left - M.right, ph = H - M.top - M.bottom;
    const inX = (v) => !spec.xrange || (v >= spec.xrange[0] && v <= spec.xrange[1]);
    const xr = spec.xrange || range(spec.series.flatMap((s) => s.x), 0);
    const yr = spec.yrange || range(spec.series.flatMap((s) => s.y.filter((_, i) => inX(s.x[i]))), 0.05);
    const sx = (v) => M.left + (v - xr[0]) / (xr[1] - xr[0] || 1) * pw;
    const sy = (v) => M.top + ph - (v - yr[0]) / (yr[1] - yr[0] || 1) * ph;
    const clip = "clip" + Math.random().toString(36).slice(2);
    el("rect", { x: M.left, y: M.top, width: pw, height: ph }, el("clipPath", { id: clip }, el("defs", {}, svg)));
    el("rect", { x: M.left, y: M.top, width: pw, height: ph, fill: "none", stroke: "#444" }, svg);

    const grid = el("g", { stroke: "#e6e6e6" }, svg);
    const labels = el("g", { fill: "#222" }, svg);
    for (const t of ticks(xr[0], xr[1])) {
      el("line", { x1: sx(t), x2: sx(t), y1: M.top, y2: M.top + ph }, grid);
      el("text", { x: sx(t), y: M.top + ph + 16, "text-anchor": "middle" }, labels).textContent = fmt(t);
    }
    for (const t of ticks(yr[0], yr[1])) {
      el("line", { x1: M.left, x2: M.left + pw, y1: sy(t), y2: sy(t) }, grid);
      el("text", { x: M.left - 6, y: sy(t) + 4, "text-anchor": "end" }, labels).textContent = fmt(t);
    }
    el("text", { x: M.left + pw / 2, y: H - 8, "text-anchor": "middle" }, labels).textContent = spec.xlabel || "";
    el("text", { x: 14, y: M.top + ph / 2, "text-anchor": "middle", transform: `rotate(-90 14 ${M.top + ph / 2})` }, labels).textContent = spec.ylabel || "";
    if (spec.title) el("text", { x: M.left, y: 18, "font-weight": "bold" }, labels).textContent = spec.title;

    const area = el("g", { "clip-path": `url(#${clip})` }, svg);
    if (spec.window && !spec.xrange)
      el("rect", { x: sx(spec.window[0]), y: M.top, width: sx(spec.window[1]) - sx(spec.window[0]), height: ph, fill: "#fff6d5" }, area);
    for (const s of spec.spans || [])
      el("rect", { x: sx(s.x0), y: M.top, width: Math.max(1, sx(s.x1) - sx(s.x0)), height: ph, fill: s.colour, "fill-opacity": 0.12 }, area)
        .appendChild(Object.assign(document.createElementNS(NS, "title"), { textContent: "sliding" }));
    spec.series.forEach((s, k) => {
      const g = el("g", { class: "series", "data-label": s.label }, area);
      let pts = [], drawn = 0;
      const flush = () => {
        if (pts.length) el("polyline", { points: pts.join(" "), fill: "none", stroke: s.colour, "stroke-width": s.width || 1.6,
          "stroke-dasharray": s.dash || "", "stroke-opacity": s.opacity || 1 }, g);
        pts = [];
      };
      for (let i = 0; i < s.x.length; i++) {
        const x = s.x[i], y = s.y[i];
        if (x === null || y === null || !inX(x)) { flush(); continue; }
        pts.push(`${sx(x).toFixed(2)},${sy(y).toFixed(2)}`);
        drawn++;
      }
      flush();
      g.setAttribute("data-points", drawn);
    });
    for (const e of spec.events || []) {
      if (!inX(e.x)) continue;
      el("line", { x1: sx(e.x), x2: sx(e.x), y1: M.top + ph, y2: M.top + ph - 7, stroke: e.colour, "stroke-width": 1.2, class: "event" }, area)
        .appendChild(Object.assign(document.createElementNS(NS, "title"), { textContent: e.label }));
    }
    legend(svg, spec.series.filter((s) => !s.hideLegend), M.left + pw - 8, M.top + 8);

    // Zoom by dragging, readout by hovering.
    const mark = el("rect", { fill: "#1f77b4", "fill-opacity": 0.12, stroke: "#1f77b4", visibility: "hidden" }, svg);
    const dot = el("circle", { r: 3.5, fill: "none", stroke: "#000", visibility: "hidden" }, svg);
    const readout = el("text", { x: M.left + 6, y: M.top + ph - 6, fill: "#333" }, svg);
    const toData = (px, py) => [xr[0] + (px - M.left) / pw * (xr[1] - xr[0]), yr[0] + (M.top + ph - py) / ph * (yr[1] - yr[0])];
    const local = (e) => { const b = svg.getBoundingClientRect(); return [(e.clientX - b.left) * W / b.width, (e.clientY - b.top) * H / b.height]; };
    let from = null;
    svg.onmousedown = (e) => { from = local(e); e.preventDefault(); };
    svg.onmousemove = (e) => {
      const [px, py] = local(e);
      if (from) {
        mark.setAttribute("x", Math.min(from[0], px)); mark.setAttribute("y", Math.min(from[1], py));
        mark.setAttribute("width", Math.abs(px - from[0])); mark.setAttribute("height", Math.abs(py - from[1]));
        mark.setAttribute("visibility", "visible");
        return;
      }
      const near = nearest(spec.series, sx, sy, px, py, inX);
      if (near) {
        dot.setAttribute("cx", sx(near.x)); dot.setAttribute("cy", sy(near.y)); dot.setAttribute("visibility", "visible");
        readout.textContent = `${near.label}: ${spec.xlabel} = ${fmt(near.x)}, ${fmt(near.y)}`;
      }
    };
    svg.onmouseup = (e) => {
      if (!from) return;
      const [px, py] = local(e);
      mark.setAttribute("visibility", "hidden");
      if (Math.abs(px - from[0]) > 6 && Math.abs(py - from[1]) > 6 && spec.onZoom) {
        const a = toData(Math.min(from[0], px), Math.max(from[1], py)), b = toData(Math.max(from[0], px), Math.min(from[1], py));
        from = null;
        spec.onZoom({ x: [a[0], b[0]], y: [a[1], b[1]] });
      }
      from = null;
    };
    svg.onmouseleave = () => { from = null; mark.setAttribute("visibility", "hidden"); dot.setAttribute("visibility", "hidden"); };
    svg.ondblclick = () => spec.onZoom && spec.onZoom(null);
  }

  function nearest(series, sx, sy, px, py, inX) {
    let best = null, bestD = 400;  // within 20 px
    for (const s of series) {
      const n = s.x.length, step = Math.max(1, Math.floor(n / 4000));
      for (let i = 0; i < n; i += step) {
        const x = s.x[i], y = s.y[i];
        if (x === null || y === null || !inX(x)) continue;
        const d = (sx(x) - px) ** 2 + (sy(y) - py) ** 2;
        if (d < bestD) { bestD = d; best = { x, y, label: s.label }; }
      }
    }
    return best;
  }

  function legend(svg, series, right, top) {
    if (!series.length) return;
    const shown = series.slice(0, 12);
    const width = Math.min(320, 34 + 7 * Math.max(...shown.map((s) => s.label.length)));
    const g = el("g", {}, svg);
    el("rect", { x: right - width, y: top, width, height: 8 + 16 * shown.length, fill: "white", "fill-opacity": 0.85, stroke: "#ccc" }, g);
    shown.forEach((s, i) => {
      const y = top + 14 + 16 * i;
      el("line", { x1: right - width + 6, x2: right - width + 26, y1: y - 4, y2: y - 4, stroke: s.colour, "stroke-width": 2, "stroke-dasharray": s.dash || "" }, g);
      el("text", { x: right - width + 30, y, fill: "#222" }, g).textContent = s.label;
    });
    if (series.length > shown.length) el("text", { x: right - width + 30, y: top + 14 + 16 * shown.length, fill: "#666" }, g).textContent = `… ${series.length - shown.length} more`;
  }

  // The plot as a PNG file (twice the screen's pixels), for the download button.
  function toPNG(svg, callback) {
    const W = svg.clientWidth, H = svg.clientHeight;
    const clone = svg.cloneNode(true);
    clone.setAttribute("xmlns", NS);
    clone.setAttribute("width", W);
    clone.setAttribute("height", H);
    const url = URL.createObjectURL(new Blob([new XMLSerializer().serializeToString(clone)], { type: "image/svg+xml" }));
    const img = new Image();
    img.onload = () => {
      const canvas = document.createElement("canvas");
      canvas.width = 2 * W; canvas.height = 2 * H;
      const ctx = canvas.getContext("2d");
      ctx.scale(2, 2);
      ctx.drawImage(img, 0, 0, W, H);
      URL.revokeObjectURL(url);
      canvas.toBlob(callback, "image/png");
    };
    img.src = url;
  }

  return { draw, toPNG, ticks, COLOURS, DASHES };
})();
