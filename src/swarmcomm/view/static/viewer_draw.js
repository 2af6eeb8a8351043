// swarmcomm view: drawing one frame on a 2D canvas, in the visual language of the PNG renders
// (swarmcomm/render.py): white arena with black walls, grey obstacles, the task's glyphs, grey
// links, agents coloured by the task's tints. Agents are disks of body_radius, to scale, with
// a white needle along their heading. Everything of one style is one path (one fill or stroke
// per colour, never one per agent), so that a thousand agents draw well within a frame.
"use strict";

// World box -> canvas: `scale` CSS px per arena px, centred on (cx, cy), y up.
SC.View = class {
  constructor() { this.cx = 500; this.cy = 500; this.scale = 1; this.w = 1; this.h = 1; }
  resize(w, h) { this.w = w; this.h = h; }
  fit(box) {
    const [x0, x1, y0, y1] = box;
    this.cx = (x0 + x1) / 2; this.cy = (y0 + y1) / 2;
    this.scale = 0.97 * Math.min(this.w / Math.max(x1 - x0, 1e-9),
                                 this.h / Math.max(y1 - y0, 1e-9));
  }
  toScreen(x, y) {
    return [this.w / 2 + (x - this.cx) * this.scale, this.h / 2 - (y - this.cy) * this.scale];
  }
  toWorld(sx, sy) {
    return [this.cx + (sx - this.w / 2) / this.scale, this.cy - (sy - this.h / 2) / this.scale];
  }
  zoom(factor, sx, sy) {
    const [x, y] = this.toWorld(sx, sy);
    this.scale *= factor;
    const [x2, y2] = this.toWorld(sx, sy);
    this.cx += x - x2; this.cy += y - y2;
  }
};

SC.PT = 1.3;  // screen px per matplotlib point at the renders' 100 dpi and ~800 px

// A marker of `size` px at screen (sx, sy): '*', 'o' filled; '+', 'x' stroked.
SC.marker = function (ctx, g, sx, sy, size) {
  const r = size / 2;
  ctx.beginPath();
  if (g.marker === "*") {
    for (let q = 0; q < 10; q++) {
      const a = Math.PI / 2 + q * Math.PI / 5, rr = q % 2 ? r * 0.42 : r;
      const x = sx + rr * Math.cos(a), y = sy - rr * Math.sin(a);
      if (q) ctx.lineTo(x, y); else ctx.moveTo(x, y);
    }
    ctx.closePath();
  } else if (g.marker === "+") {
    ctx.moveTo(sx - r, sy); ctx.lineTo(sx + r, sy);
    ctx.moveTo(sx, sy - r); ctx.lineTo(sx, sy + r);
  } else if (g.marker === "x") {
    const c = r * Math.SQRT1_2;
    ctx.moveTo(sx - c, sy - c); ctx.lineTo(sx + c, sy + c);
    ctx.moveTo(sx - c, sy + c); ctx.lineTo(sx + c, sy - c);
  } else {
    ctx.arc(sx, sy, r, 0, 2 * Math.PI);
  }
  if (g.marker === "+" || g.marker === "x") {
    ctx.strokeStyle = g.edge && g.edge !== "none" ? g.edge : g.colour;
    ctx.lineWidth = Math.max(g.edge_width, 1) * SC.PT;
    ctx.stroke();
    return;
  }
  ctx.fillStyle = g.colour;
  ctx.fill();
  if (g.edge && g.edge !== "none" && g.edge_width > 0) {
    ctx.strokeStyle = g.edge;
    ctx.lineWidth = g.edge_width * SC.PT;
    ctx.stroke();
  }
};

// The task's glyphs with lo <= z < hi, in world coordinates (markers in screen px).
SC.drawGlyphs = function (ctx, shapes, lo, hi, view, size, dpr) {
  const s = view.scale;
  for (const g of shapes) {
    if (g.z < lo || g.z >= hi) continue;
    ctx.globalAlpha = g.alpha === undefined ? 1 : g.alpha;
    if (g.kind === "marker") {
      ctx.save();
      ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
      ctx.setLineDash([]);
      for (const [x, y] of g.xy) {
        const [sx, sy] = view.toScreen(x, y);
        SC.marker(ctx, g, sx, sy, g.size * SC.PT);
      }
      ctx.restore();
      continue;
    }
    const r = g.kind === "disk" ? Math.max(g.r, g.min_size * size) : g.r;
    ctx.beginPath();
    for (const [x, y] of g.xy) { ctx.moveTo(x + r, y); ctx.arc(x, y, r, 0, 2 * Math.PI); }
    if (g.kind === "disk") {
      if (g.face !== "none") { ctx.fillStyle = g.face; ctx.fill(); }
      if (g.edge !== "none" && g.lw > 0) {
        ctx.setLineDash([]);
        ctx.strokeStyle = g.edge; ctx.lineWidth = g.lw * SC.PT / s; ctx.stroke();
      }
    } else {
      ctx.setLineDash(g.dashed ? [5 / s, 3 / s] : []);
      ctx.strokeStyle = g.colour; ctx.lineWidth = g.lw * SC.PT / s; ctx.stroke();
      ctx.setLineDash([]);
    }
  }
  ctx.globalAlpha = 1;
};

// Above this many pairs, links are rasterised by SC.LinkRaster (1-px lines blended into a
// coverage buffer, then one image): at N = 1000 (about 10,000 pairs under the visual model,
// 48,000 under the metric one) that keeps 60 frames/s in software where stroking a path of
// them drops to 40 or less (benchmarks/view_fps.py), and in a graph that dense the lines look
// the same; below, links are stroked (antialiased) as in the PNG renders.
SC.RASTER_PAIRS = 6000;

// Links as 1-px lines in a screen-sized coverage buffer, then one image of the link colour.
SC.LinkRaster = class {
  constructor() { this.w = 0; this.h = 0; }
  ensure(w, h) {
    if (w === this.w && h === this.h) return;
    this.w = w; this.h = h;
    this.cov = new Uint8Array(w * h);
    this.canvas = document.createElement("canvas");
    this.canvas.width = w; this.canvas.height = h;
    this.ctx = this.canvas.getContext("2d");
    this.image = this.ctx.createImageData(w, h);
    this.u32 = new Uint32Array(this.image.data.buffer);
  }
  // Segments of pairs lo..hi-1 (device px through the affine map a, e, g: x' = a x + e,
  // y' = -a y + g), clipped to the canvas, stepped in 16.16 fixed point; each pixel's
  // coverage c += (255 - c) * alpha; then one image of `colour` drawn on ctx.
  draw(ctx, p, base, f, N, a, e, g, colour, alpha) {
    const w = this.w, h = this.h, cov = this.cov;
    // the clip box keeps every stepped point inside the canvas despite fixed-point rounding
    const W = w - 0.5, H = h - 0.5, L = 0.5;
    cov.fill(0);
    const k = Math.round(alpha * 256);
    let bx0 = w, by0 = h, bx1 = -1, by1 = -1;
    for (let q = f.lo; q < f.hi; q++) {
      const i = f.a[q], j = f.b[q];
      if (j >= N) continue;
      let x0 = a * p[base + 2 * i] + e, y0 = -a * p[base + 2 * i + 1] + g;
      let x1 = a * p[base + 2 * j] + e, y1 = -a * p[base + 2 * j + 1] + g;
      if (x0 < L || x0 > W || y0 < L || y0 > H || x1 < L || x1 > W || y1 < L || y1 > H) {
        // Liang-Barsky clipping to [L, W] x [L, H]
        const dx = x1 - x0, dy = y1 - y0;
        let t0 = 0, t1 = 1, out = false;
        for (let m = 0; m < 4 && !out; m++) {
          const pm = m === 0 ? -dx : m === 1 ? dx : m === 2 ? -dy : dy;
          const qm = m === 0 ? x0 - L : m === 1 ? W - x0 : m === 2 ? y0 - L : H - y0;
          if (pm === 0) { out = qm < 0; continue; }
          const r = qm / pm;
          if (pm < 0) { if (r > t1) out = true; else if (r > t0) t0 = r; }
          else if (r < t0) out = true; else if (r < t1) t1 = r;
        }
        if (out) continue;
        x1 = x0 + t1 * dx; y1 = y0 + t1 * dy; x0 += t0 * dx; y0 += t0 * dy;
      }
      const n = Math.ceil(Math.max(Math.abs(x1 - x0), Math.abs(y1 - y0))) || 1;
      let xi = (x0 * 65536) | 0, yi = (y0 * 65536) | 0;
      const sx = (((x1 - x0) / n) * 65536) | 0, sy = (((y1 - y0) / n) * 65536) | 0;
      for (let t = 0; t <= n; t++) {
        const o = (yi >> 16) * w + (xi >> 16), c = cov[o];
        cov[o] = c + (((255 - c) * k) >> 8);
        xi += sx; yi += sy;
      }
      const lx = (x0 < x1 ? x0 : x1) | 0, hx = (x0 < x1 ? x1 : x0) | 0;
      const ly = (y0 < y1 ? y0 : y1) | 0, hy = (y0 < y1 ? y1 : y0) | 0;
      if (lx < bx0) bx0 = lx;
      if (hx > bx1) bx1 = hx;
      if (ly < by0) by0 = ly;
      if (hy > by1) by1 = hy;
    }
    if (bx1 < 0) return;
    bx0 = Math.max(0, bx0 - 1); by0 = Math.max(0, by0 - 1);
    bx1 = Math.min(w - 1, bx1 + 1); by1 = Math.min(h - 1, by1 + 1);
    const rgb = parseInt(colour.slice(1), 16);
    const low = ((rgb & 0xff) << 16) | (rgb & 0xff00) | (rgb >> 16);  // bytes R, G, B
    const u32 = this.u32;
    for (let y = by0; y <= by1; y++) {
      for (let o = y * w + bx0, end = y * w + bx1; o <= end; o++) u32[o] = (cov[o] << 24) | low;
    }
    const bw = bx1 - bx0 + 1, bh = by1 - by0 + 1;
    this.ctx.putImageData(this.image, 0, 0, bx0, by0, bw, bh);
    ctx.save();
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.drawImage(this.canvas, bx0, by0, bw, bh, bx0, by0, bw, bh);
    ctx.restore();
  }
};
SC.raster = new SC.LinkRaster();

// Links of one model in frame k: one path for agent-agent pairs, one for pairs with a body.
// Another model's links (`other`) are drawn bolder than the trial's, to stand out from them.
SC.drawLinks = function (ctx, trial, k, f, colour, s, other) {
  const style = trial.json.style;
  const p = trial.nodes, base = k * trial.M * 2, N = trial.N;
  const pairs = f.hi - f.lo;
  const dense = pairs / (3 * Math.max(N, 1));
  let alpha = dense <= 1 ? 0.45 : Math.max(0.12, 0.45 / Math.sqrt(dense));
  if (other) alpha = Math.min(1, 1.6 * alpha);
  let body = 0;
  for (let q = f.lo; q < f.hi; q++) if (f.b[q] >= N) body++;
  if (pairs - body > SC.RASTER_PAIRS) {
    const m = ctx.getTransform();
    SC.raster.ensure(ctx.canvas.width, ctx.canvas.height);
    SC.raster.draw(ctx, p, base, f, N, m.a, m.e, m.f, colour, alpha);
  } else {
    ctx.beginPath();
    for (let q = f.lo; q < f.hi; q++) {
      const a = f.a[q], b = f.b[q];
      if (b >= N) continue;
      ctx.moveTo(p[base + 2 * a], p[base + 2 * a + 1]);
      ctx.lineTo(p[base + 2 * b], p[base + 2 * b + 1]);
    }
    ctx.strokeStyle = colour;
    ctx.globalAlpha = alpha;
    ctx.lineWidth = (dense <= 1 ? 0.5 : 0.35) * (other ? 2 : 1) * SC.PT / s;
    ctx.stroke();
  }
  if (body) {
    ctx.beginPath();
    for (let q = f.lo; q < f.hi; q++) {
      const a = f.a[q], b = f.b[q];
      if (b < N) continue;
      ctx.moveTo(p[base + 2 * a], p[base + 2 * a + 1]);
      ctx.lineTo(p[base + 2 * b], p[base + 2 * b + 1]);
    }
    ctx.strokeStyle = style.leader_link; ctx.globalAlpha = 0.6; ctx.lineWidth = 0.7 * SC.PT / s;
    ctx.stroke();
  }
  ctx.globalAlpha = 1;
  return pairs;
};

// Segments from agent i to each node of `js` in one style.
SC.drawRays = function (ctx, trial, k, i, js, colour, width, dashed, s, alpha) {
  if (!js || !js.length) return;
  const p = trial.nodes, base = k * trial.M * 2;
  const x = p[base + 2 * i], y = p[base + 2 * i + 1];
  ctx.beginPath();
  for (const j of js) { ctx.moveTo(x, y); ctx.lineTo(p[base + 2 * j], p[base + 2 * j + 1]); }
  ctx.setLineDash(dashed ? [4 / s, 3 / s] : []);
  ctx.strokeStyle = colour; ctx.lineWidth = width / s; ctx.globalAlpha = alpha;
  ctx.stroke();
  ctx.setLineDash([]);
  ctx.globalAlpha = 1;
};

// Rings around nodes (the clicked agent, its N_i).
SC.drawRings = function (ctx, trial, k, js, radius, colour, width, dashed, s) {
  if (!js || !js.length) return;
  const p = trial.nodes, base = k * trial.M * 2;
  ctx.beginPath();
  for (const j of js) {
    const x = p[base + 2 * j], y = p[base + 2 * j + 1];
    ctx.moveTo(x + radius, y); ctx.arc(x, y, radius, 0, 2 * Math.PI);
  }
  ctx.setLineDash(dashed ? [2 / s, 2 / s] : []);
  ctx.strokeStyle = colour; ctx.lineWidth = width / s; ctx.stroke();
  ctx.setLineDash([]);
};

// One frame. opts: {links: [{colour, frame}], selected, neighbours, occluded, focus}.
// Returns {agents, pairs}: what was drawn.
SC.drawFrame = function (ctx, dpr, trial, k, view, opts) {
  const j = trial.json, s = view.scale, N = trial.N, r = trial.r;
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  ctx.fillStyle = "#e9ecf0";
  ctx.fillRect(0, 0, view.w, view.h);
  const a = s * dpr;
  ctx.setTransform(a, 0, 0, -a, dpr * (view.w / 2 - view.cx * s), dpr * (view.h / 2 + view.cy * s));
  const [W, H] = j.arena;
  ctx.fillStyle = "#ffffff";
  ctx.fillRect(0, 0, W, H);
  const size = Math.max(1.2 * r, 4.5 / s);  // the renders' agent size, for glyphs' min_size
  const shapes = j.shapes[j.shape_of[k]];
  SC.drawGlyphs(ctx, shapes, -Infinity, 2, view, size, dpr);
  if (j.obstacles.length) {
    ctx.beginPath();
    for (const [x, y, rad] of j.obstacles) { ctx.moveTo(x + rad, y); ctx.arc(x, y, rad, 0, 2 * Math.PI); }
    ctx.fillStyle = j.style.obstacle; ctx.fill();
    ctx.strokeStyle = j.style.obstacle_edge; ctx.lineWidth = 0.8 * SC.PT / s; ctx.stroke();
  }
  SC.drawGlyphs(ctx, shapes, 2, 4, view, size, dpr);
  let pairs = 0;
  for (const l of opts.links) {
    if (l.frame) pairs += SC.drawLinks(ctx, trial, k, l.frame, l.colour, s, l.other);
  }
  SC.drawGlyphs(ctx, shapes, 4, 5, view, size, dpr);
  const sel = opts.selected;
  if (sel >= 0 && sel < N) {
    // occluded lines of sight faint (as in `swarmcomm figure models`), N_i bold
    SC.drawRays(ctx, trial, k, sel, opts.occluded, j.style.occluded, 0.8, true, s, 0.45);
    SC.drawRays(ctx, trial, k, sel, opts.neighbours, opts.focus, 1.6, false, s, 0.9);
  }
  // agents: one filled path per colour, one outline path, one path of heading needles
  const p = trial.nodes, base = k * trial.M * 2, cols = trial.colours, cb = k * N;
  const palette = j.palette;
  for (let c = 0; c < palette.length; c++) {
    ctx.beginPath();
    let any = false;
    for (let i = 0; i < N; i++) {
      if (cols[cb + i] !== c) continue;
      const x = p[base + 2 * i], y = p[base + 2 * i + 1];
      ctx.moveTo(x + r, y); ctx.arc(x, y, r, 0, 2 * Math.PI);
      any = true;
    }
    if (any) { ctx.fillStyle = palette[c]; ctx.fill(); }
  }
  const screenR = r * s;
  if (screenR >= 1.5) {
    ctx.beginPath();
    for (let i = 0; i < N; i++) {
      const x = p[base + 2 * i], y = p[base + 2 * i + 1];
      ctx.moveTo(x + r, y); ctx.arc(x, y, r, 0, 2 * Math.PI);
    }
    ctx.strokeStyle = "#000"; ctx.lineWidth = 0.35 / s; ctx.stroke();
  }
  if (screenR >= 2.5) {
    ctx.beginPath();
    const hd = trial.head;
    for (let i = 0; i < N; i++) {
      const x = p[base + 2 * i], y = p[base + 2 * i + 1], h = hd[cb + i];
      ctx.moveTo(x, y); ctx.lineTo(x + 0.9 * r * Math.cos(h), y + 0.9 * r * Math.sin(h));
    }
    ctx.strokeStyle = "#fff"; ctx.lineWidth = 0.22 * r; ctx.lineCap = "round"; ctx.stroke();
    ctx.lineCap = "butt";
  }
  if (sel >= 0 && sel < N) {
    const pad = r + 2.5 / s;
    SC.drawRings(ctx, trial, k, opts.neighbours, pad, opts.focus, 1.4, false, s);
    SC.drawRings(ctx, trial, k, opts.occluded, pad, j.style.occluded, 0.8, true, s);
    SC.drawRings(ctx, trial, k, [sel], r + 4 / s, "#000", 2.2, false, s);
  }
  SC.drawGlyphs(ctx, shapes, 5, Infinity, view, size, dpr);
  ctx.strokeStyle = "#000"; ctx.lineWidth = 1.2 * SC.PT / s;
  ctx.strokeRect(0, 0, W, H);
  ctx.setTransform(1, 0, 0, 1, 0, 0);
  return {agents: N, pairs: pairs};
};

// A legend swatch (what the label's shapes look like) on a small canvas.
SC.swatch = function (entry) {
  const c = document.createElement("canvas");
  const dpr = window.devicePixelRatio || 1, w = 30, h = 18;
  c.width = w * dpr; c.height = h * dpr; c.style.width = w + "px"; c.style.height = h + "px";
  const ctx = c.getContext("2d");
  ctx.scale(dpr, dpr);
  for (const g of entry.swatches) {
    ctx.globalAlpha = g.alpha === undefined ? 1 : g.alpha;
    if (g.kind === "agent") {
      ctx.beginPath(); ctx.arc(w / 2, h / 2, 6, 0, 2 * Math.PI);
      ctx.fillStyle = g.face; ctx.fill(); ctx.strokeStyle = "#000"; ctx.lineWidth = 0.6; ctx.stroke();
      ctx.beginPath(); ctx.moveTo(w / 2, h / 2); ctx.lineTo(w / 2 + 5.4, h / 2);
      ctx.strokeStyle = "#fff"; ctx.lineWidth = 1.8; ctx.lineCap = "round"; ctx.stroke();
      ctx.lineCap = "butt";
    } else if (g.kind === "line") {
      ctx.beginPath(); ctx.moveTo(2, h / 2); ctx.lineTo(w - 2, h / 2);
      ctx.setLineDash(g.dashed ? [4, 3] : []);
      ctx.strokeStyle = g.colour; ctx.lineWidth = 1.5; ctx.stroke(); ctx.setLineDash([]);
    } else if (g.kind === "marker") {
      SC.marker(ctx, g, w / 2, h / 2, Math.min(g.size, 9) * SC.PT);
    } else {
      ctx.beginPath(); ctx.arc(w / 2, h / 2, 7, 0, 2 * Math.PI);
      if (g.kind === "disk") {
        if (g.face !== "none") { ctx.fillStyle = g.face; ctx.fill(); }
        if (g.edge !== "none" && g.lw > 0) { ctx.strokeStyle = g.edge; ctx.lineWidth = g.lw * SC.PT; ctx.stroke(); }
      } else {
        ctx.setLineDash(g.dashed ? [3, 2] : []);
        ctx.strokeStyle = g.colour; ctx.lineWidth = g.lw * SC.PT; ctx.stroke(); ctx.setLineDash([]);
      }
    }
  }
  return c;
};
