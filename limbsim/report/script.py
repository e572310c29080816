"""The reports' style sheet and script, inlined into every page (no library, no network).

The script reads the page's JSON (``#limbsim-data``) and draws, as inline SVG:

* a map (``kind: "map"``): a heat map of one variable over the (x, z) cells, a colour bar
  (log scale when the values span more than a factor of 20, as the maps' PNG), axes in m; hovering
  a cell shows every variable of that cell in ``#tooltip``;
* a task (``kind: "task"``): the 3CC-r residual capacity of every joint over time (solid) with
  its target load (dashed) and the rests shaded; hovering shows the nearest sample's values.

Every number shown is a ``td.num`` carrying ``data-var`` (the variable), ``data-label`` (the
muscle or joint, where there is one) and ``data-value``: the exact number of the data
(JavaScript's shortest round-trip text of the double, as Python's ``repr``), beside its
rounded text. Text from the data is set with ``textContent`` only.
"""

STYLE = r"""
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 1.5em; color: #222; }
h1 { font-size: 1.4em; margin-bottom: 0.2em; }
h2 { font-size: 1.1em; margin-top: 1.6em; }
p.meta { color: #555; margin-top: 0; }
table { border-collapse: collapse; font-size: 0.85em; }
th, td { border: 1px solid #ccc; padding: 2px 6px; text-align: left; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
.table-wrap { overflow-x: auto; }
ul.notes { font-size: 0.85em; color: #444; }
svg text { font-size: 11px; fill: #333; }
svg .axis line, svg .axis path { stroke: #666; }
svg .cell:hover { stroke: #000; stroke-width: 1.5; }
#tooltip { position: fixed; z-index: 10; background: #fff; border: 1px solid #888;
  box-shadow: 0 2px 6px rgba(0,0,0,0.25); padding: 6px; font-size: 12px; max-height: 80vh;
  overflow: auto; pointer-events: none; }
#tooltip table { font-size: 11px; margin-top: 4px; }
#tooltip .tip-title { font-weight: 600; }
"""

SCRIPT = r"""
(function () {
  "use strict";
  var NS = "http://www.w3.org/2000/svg";
  var data = JSON.parse(document.getElementById("limbsim-data").textContent);
  var tip = document.getElementById("tooltip");
  var VIRIDIS = [[68, 1, 84], [72, 40, 120], [62, 74, 137], [49, 104, 142], [38, 130, 142],
                 [31, 158, 137], [53, 183, 121], [109, 205, 89], [180, 222, 44], [253, 231, 37]];
  var PALETTE = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2",
                 "#7f7f7f", "#bcbd22", "#17becf"];

  function svgEl(name, attrs, parent) {
    var e = document.createElementNS(NS, name);
    Object.keys(attrs).forEach(function (k) { e.setAttribute(k, String(attrs[k])); });
    if (parent) { parent.appendChild(e); }
    return e;
  }
  function htmlEl(name, attrs, parent, text) {
    var e = document.createElement(name);
    Object.keys(attrs).forEach(function (k) { e.setAttribute(k, String(attrs[k])); });
    if (text !== undefined) { e.textContent = text; }
    if (parent) { parent.appendChild(e); }
    return e;
  }
  function svgText(parent, x, y, text, anchor) {
    var t = svgEl("text", {x: x, y: y, "text-anchor": anchor || "middle"}, parent);
    t.textContent = text;
    return t;
  }
  function fmt(v) {
    if (v === null || v === undefined) { return "\u2013"; }
    if (typeof v !== "number") { return String(v); }
    if (Number.isInteger(v)) { return String(v); }
    return String(Number(v.toPrecision(6)));
  }
  function colour(t) {
    var s = Math.min(1, Math.max(0, t)) * (VIRIDIS.length - 1);
    var i = Math.min(VIRIDIS.length - 2, Math.floor(s)), f = s - i;
    var c = VIRIDIS[i].map(function (a, k) { return Math.round(a + f * (VIRIDIS[i + 1][k] - a)); });
    return "rgb(" + c.join(",") + ")";
  }
  function niceTicks(lo, hi, n) {
    if (!(hi > lo)) { return [lo]; }
    var raw = (hi - lo) / n, mag = Math.pow(10, Math.floor(Math.log10(raw)));
    var step = [1, 2, 5, 10].map(function (m) { return m * mag; })
      .filter(function (s) { return s >= raw; })[0];
    var out = [];
    for (var v = Math.ceil(lo / step) * step; v <= hi + 1e-9 * step; v += step) {
      out.push(Math.abs(v) < 1e-12 * step ? 0 : v);
    }
    return out;
  }
  function valueCell(tr, name, label, value, shown) {
    var attrs = {"class": "num", "data-var": name,
                 "data-value": value === null || value === undefined ? "null" : String(value)};
    if (label !== undefined) { attrs["data-label"] = label; }
    return htmlEl("td", attrs, tr, shown !== undefined ? shown : fmt(value));
  }
  function place(ev) {
    var x = ev.clientX + 16, y = ev.clientY + 16;
    var w = tip.offsetWidth, h = tip.offsetHeight;
    if (x + w > window.innerWidth) { x = Math.max(0, ev.clientX - w - 16); }
    if (y + h > window.innerHeight) { y = Math.max(0, window.innerHeight - h - 4); }
    tip.style.left = x + "px";
    tip.style.top = y + "px";
  }
  function hide() { tip.hidden = true; }

  // ---------------------------------------------------------------- the map
  function drawMap(d) {
    var host = document.getElementById("map-plot");
    var nx = d.x.length, nz = d.z.length, grid = d.grids[d.shown];
    var cs = Math.max(3, Math.min(30, Math.floor(560 / Math.max(nx, nz, 1))));
    var left = 64, top = 16, pw = nx * cs, ph = nz * cs;
    var width = left + pw + 110, height = top + ph + 48;
    var svg = svgEl("svg", {id: "map-svg", width: width, height: height,
                            viewBox: "0 0 " + width + " " + height, role: "img"}, host);
    var finite = [];
    grid.values.forEach(function (row) {
      row.forEach(function (v) { if (v !== null) { finite.push(v); } });
    });
    var lo = finite.length ? Math.min.apply(null, finite) : 0;
    var hi = finite.length ? Math.max.apply(null, finite) : 1;
    var log = lo > 0 && hi / lo > 20;
    function frac(v) {
      if (!(hi > lo)) { return 0.5; }
      return log ? (Math.log(v) - Math.log(lo)) / (Math.log(hi) - Math.log(lo)) : (v - lo) / (hi - lo);
    }
    var cells = svgEl("g", {"class": "cells"}, svg);
    for (var iz = 0; iz < nz; iz++) {
      for (var ix = 0; ix < nx; ix++) {
        var v = grid.values[iz][ix];
        svgEl("rect", {"class": "cell", x: left + ix * cs, y: top + (nz - 1 - iz) * cs,
                       width: cs, height: cs, fill: v === null ? "#d9d9d9" : colour(frac(v)),
                       "data-ix": ix, "data-iz": iz}, cells);
      }
    }
    cells.addEventListener("mouseover", function (ev) {
      var r = ev.target;
      if (!r.classList || !r.classList.contains("cell")) { return; }
      cellTip(d, Number(r.getAttribute("data-iz")), Number(r.getAttribute("data-ix")), ev);
    });
    cells.addEventListener("mousemove", place);
    cells.addEventListener("mouseleave", hide);
    var axis = svgEl("g", {"class": "axis"}, svg);
    var dx = nx > 1 ? d.x[1] - d.x[0] : 1, dz = nz > 1 ? d.z[1] - d.z[0] : 1;
    function px(x) { return left + ((x - d.x[0]) / dx + 0.5) * cs; }
    function pz(z) { return top + ph - ((z - d.z[0]) / dz + 0.5) * cs; }
    svgEl("rect", {x: left, y: top, width: pw, height: ph, fill: "none", stroke: "#666"}, axis);
    niceTicks(d.x[0], d.x[nx - 1], 6).forEach(function (x) {
      svgEl("line", {x1: px(x), x2: px(x), y1: top + ph, y2: top + ph + 4}, axis);
      svgText(axis, px(x), top + ph + 16, fmt(x));
    });
    niceTicks(d.z[0], d.z[nz - 1], 6).forEach(function (z) {
      svgEl("line", {x1: left - 4, x2: left, y1: pz(z), y2: pz(z)}, axis);
      svgText(axis, left - 6, pz(z) + 4, fmt(z), "end");
    });
    svgText(axis, left + pw / 2, top + ph + 36, "x (m)");
    var zl = svgText(axis, 14, top + ph / 2, "z (m)");
    zl.setAttribute("transform", "rotate(-90 14 " + (top + ph / 2) + ")");
    if (d.shoulder) {
      svgEl("circle", {cx: px(d.shoulder[0]), cy: pz(d.shoulder[1]), r: 4, fill: "#fff",
                       stroke: "#000", "class": "shoulder", "pointer-events": "none"}, axis);
    }
    var bar = svgEl("g", {"class": "colourbar"}, svg), bx = left + pw + 20, steps = 40;
    for (var k = 0; k < steps; k++) {
      svgEl("rect", {x: bx, y: top + ph * (1 - (k + 1) / steps), width: 14,
                     height: ph / steps + 0.5, fill: colour((k + 0.5) / steps)}, bar);
    }
    svgText(bar, bx + 18, top + 8, fmt(hi), "start");
    svgText(bar, bx + 18, top + ph, fmt(lo), "start");
    svgText(bar, bx + 18, top + ph / 2, (grid.units || "") + (log ? " (log)" : ""), "start");
  }

  function cellTip(d, iz, ix, ev) {
    tip.textContent = "";
    htmlEl("div", {"class": "tip-title"}, tip, "cell x " + fmt(d.x[ix]) + " m, z " + fmt(d.z[iz]) + " m");
    var table = htmlEl("table", {"class": "scalars"}, tip);
    var tr = htmlEl("tr", {}, table);
    htmlEl("th", {}, tr, "x");
    valueCell(tr, "x", undefined, d.x[ix]);
    htmlEl("td", {}, tr, "m");
    tr = htmlEl("tr", {}, table);
    htmlEl("th", {}, tr, "z");
    valueCell(tr, "z", undefined, d.z[iz]);
    htmlEl("td", {}, tr, "m");
    d.grids.forEach(function (g) {
      var v = g.values[iz][ix], row = htmlEl("tr", {}, table);
      htmlEl("th", {title: g.long_name || ""}, row, g.name);
      var shown = g.flags && v !== null && g.flags[String(v)] !== undefined ?
        g.flags[String(v)] + " (" + v + ")" : undefined;
      valueCell(row, g.name, undefined, v, shown);
      htmlEl("td", {}, row, g.units || "");
    });
    if (d.vectors.length) {
      var vt = htmlEl("table", {"class": "vectors"}, tip), head = htmlEl("tr", {}, vt);
      htmlEl("th", {}, head, d.vectors[0].dim);
      d.vectors.forEach(function (vec) {
        htmlEl("th", {title: vec.long_name || ""}, head, vec.name + (vec.units ? " (" + vec.units + ")" : ""));
      });
      d.vectors[0].labels.forEach(function (label, k) {
        var row = htmlEl("tr", {}, vt);
        htmlEl("th", {}, row, label);
        d.vectors.forEach(function (vec) { valueCell(row, vec.name, label, vec.values[iz][ix][k]); });
      });
    }
    tip.setAttribute("data-iz", iz);
    tip.setAttribute("data-ix", ix);
    tip.hidden = false;
    place(ev);
  }

  // ---------------------------------------------------------------- the task
  function drawTask(d) {
    var host = document.getElementById("fatigue-plot");
    var left = 56, right = 150, top = 14, bottom = 44, pw = 640, ph = 300;
    var width = left + pw + right, height = top + ph + bottom;
    var svg = svgEl("svg", {id: "fatigue-svg", width: width, height: height,
                            viewBox: "0 0 " + width + " " + height, role: "img"}, host);
    var t = d.time_s, tEnd = t.length ? t[t.length - 1] : 1;
    function xs(v) { return left + (tEnd > 0 ? v / tEnd : 0) * pw; }
    function ys(f) { return top + (1 - f) * ph; }
    var axis = svgEl("g", {"class": "axis"}, svg);
    d.steps.forEach(function (s) {
      if (s.kind === "rest") {
        svgEl("rect", {"class": "rest", x: xs(s.start_s), y: top, height: ph, fill: "#e8f4e8",
                       width: Math.max(0, xs(s.start_s + s.duration_s) - xs(s.start_s))}, axis);
      }
    });
    [0, 0.25, 0.5, 0.75, 1].forEach(function (f) {
      svgEl("line", {x1: left, x2: left + pw, y1: ys(f), y2: ys(f), stroke: "#e0e0e0"}, axis);
      svgText(axis, left - 6, ys(f) + 4, String(Math.round(100 * f)) + " %", "end");
    });
    niceTicks(0, tEnd, 8).forEach(function (v) {
      svgEl("line", {x1: xs(v), x2: xs(v), y1: top + ph, y2: top + ph + 4}, axis);
      svgText(axis, xs(v), top + ph + 16, fmt(v));
    });
    svgEl("rect", {x: left, y: top, width: pw, height: ph, fill: "none", stroke: "#666"}, axis);
    svgText(axis, left + pw / 2, top + ph + 36, "time (s)");
    // stepped: the value holds from each sample to the next (the target load), so each
    // sample starts with a vertical segment from the previous value
    function polyline(series, attrs, stepped) {
      var parts = [], current = [];
      series.forEach(function (v, i) {
        if (v === null) { if (current.length) { parts.push(current); } current = []; return; }
        if (stepped && current.length) {
          current.push(xs(t[i]).toFixed(2) + "," + ys(series[i - 1]).toFixed(2));
        }
        current.push(xs(t[i]).toFixed(2) + "," + ys(v).toFixed(2));
      });
      if (current.length) { parts.push(current); }
      parts.forEach(function (p) {
        var a = Object.assign({points: p.join(" "), fill: "none"}, attrs);
        svgEl("polyline", a, svg);
      });
    }
    d.joints.forEach(function (joint, j) {
      var c = PALETTE[j % PALETTE.length];
      polyline(d.target[j], {"class": "target", stroke: c, "stroke-dasharray": "4 3",
                             "stroke-width": 1, "data-joint": joint}, true);
      polyline(d.capacity[j], {"class": "capacity", stroke: c, "stroke-width": 2,
                               "data-joint": joint});
      var ly = top + 10 + 18 * j;
      svgEl("line", {x1: left + pw + 12, x2: left + pw + 32, y1: ly, y2: ly, stroke: c,
                     "stroke-width": 2}, svg);
      svgText(svg, left + pw + 36, ly + 4, joint, "start");
    });
    var ly2 = top + 14 + 18 * d.joints.length;
    svgText(svg, left + pw + 12, ly2, "solid: residual capacity", "start");
    svgText(svg, left + pw + 12, ly2 + 14, "dashed: target load", "start");
    svgText(svg, left + pw + 12, ly2 + 28, "green: rest", "start");
    var cursor = svgEl("line", {"class": "cursor", x1: left, x2: left, y1: top, y2: top + ph,
                                stroke: "#000", "stroke-width": 1, visibility: "hidden"}, svg);
    var overlay = svgEl("rect", {id: "fatigue-overlay", x: left, y: top, width: pw, height: ph,
                                 fill: "#000", "fill-opacity": 0}, svg);
    overlay.addEventListener("mousemove", function (ev) {
      var box = overlay.getBoundingClientRect();
      var at = (ev.clientX - box.left) / box.width * tEnd, i = nearest(t, at);
      cursor.setAttribute("x1", xs(t[i]));
      cursor.setAttribute("x2", xs(t[i]));
      cursor.setAttribute("visibility", "visible");
      sampleTip(d, i, ev);
    });
    overlay.addEventListener("mouseleave", function () {
      cursor.setAttribute("visibility", "hidden");
      hide();
    });
  }

  function nearest(t, at) {
    var lo = 0, hi = t.length - 1;
    while (hi - lo > 1) { var mid = (lo + hi) >> 1; if (t[mid] <= at) { lo = mid; } else { hi = mid; } }
    return Math.abs(t[hi] - at) < Math.abs(at - t[lo]) ? hi : lo;
  }

  function pct(v) { return v === null ? "\u2013" : (100 * v).toFixed(2) + " %"; }

  function sampleTip(d, i, ev) {
    tip.textContent = "";
    htmlEl("div", {"class": "tip-title"}, tip, "t = " + fmt(d.time_s[i]) + " s");
    var table = htmlEl("table", {}, tip), head = htmlEl("tr", {}, table);
    ["joint", "residual capacity", "target load"].forEach(function (h) { htmlEl("th", {}, head, h); });
    var row0 = htmlEl("tr", {}, table);
    htmlEl("th", {}, row0, "time");
    valueCell(row0, "time_s", undefined, d.time_s[i], fmt(d.time_s[i]) + " s");
    htmlEl("td", {}, row0, "");
    d.joints.forEach(function (joint, j) {
      var row = htmlEl("tr", {}, table);
      htmlEl("th", {}, row, joint);
      valueCell(row, "residual_capacity", joint, d.capacity[j][i], pct(d.capacity[j][i]));
      valueCell(row, "target_load_fraction", joint, d.target[j][i], pct(d.target[j][i]));
    });
    tip.setAttribute("data-index", i);
    tip.hidden = false;
    place(ev);
  }

  if (data.kind === "map") { drawMap(data); }
  else if (data.kind === "task") { drawTask(data); }
  document.body.setAttribute("data-drawn", data.kind);
})();
"""
