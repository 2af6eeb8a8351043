// swarmcomm view: the trial's data in the page (typed arrays), links, lines of sight.
// A trial comes as JSON from /api/run or embedded in a self-contained file
// (swarmcomm/view/data.py); its arrays are base64 of little-endian typed arrays.
"use strict";

const SC = {};

// {dtype, shape, b64} -> Float32Array | Uint8Array | Uint16Array | Uint32Array
SC.decode = function (packed) {
  let bytes;
  if (typeof Uint8Array.fromBase64 === "function") {
    bytes = Uint8Array.fromBase64(packed.b64);
  } else {
    const bin = atob(packed.b64);
    bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
  }
  const buf = bytes.buffer;
  switch (packed.dtype) {
    case "f32": return new Float32Array(buf);
    case "u8": return bytes;
    case "u16": return new Uint16Array(buf);
    case "u32": return new Uint32Array(buf);
  }
  throw new Error("unknown dtype " + packed.dtype);
};

// One recorded trial: T frames of N agents (M nodes: agents, then bodies such as the leader).
SC.Trial = class {
  constructor(json) {
    this.json = json;
    this.run = json.run;
    this.T = json.frames;
    this.N = json.N;
    this.M = json.M;
    this.t = json.t;
    this.nodes = SC.decode(json.nodes);     // [T, M, 2] px
    this.head = SC.decode(json.head);       // [T, N] rad
    this.occ = SC.decode(json.occ);         // [T, K, 3] x, y, radius px
    this.K = json.occ.shape[1];
    this.colours = SC.decode(json.colours); // [T, N] palette index
    this.r = json.body_radius;
  }
  x(k, i) { return this.nodes[(k * this.M + i) * 2]; }
  y(k, i) { return this.nodes[(k * this.M + i) * 2 + 1]; }
  title(k) {
    const j = this.json;
    const note = j.status[k];
    return `${j.task} · ${j.model} · t=${this.t[k]}` + (note ? ` · ${note}` : "");
  }
  // The agent nearest to (x, y) within `reach` px, or -1.
  nearest(k, x, y, reach) {
    let best = -1, bd = reach * reach;
    const base = k * this.M * 2, p = this.nodes;
    for (let i = 0; i < this.N; i++) {
      const dx = p[base + 2 * i] - x, dy = p[base + 2 * i + 1] - y;
      const d = dx * dx + dy * dy;
      if (d <= bd) { bd = d; best = i; }
    }
    return best;
  }
};

// The links of one model: chunks of frames, each pairs (a < b) with their directions
// (way 1: b in N_a, 2: a in N_b, 3: both).
SC.Links = class {
  constructor(model) {
    this.model = model;
    this.chunks = [];   // {start, stop, a, b, way, off}
    this.pending = new Set();
  }
  add(json) {
    const count = SC.decode(json.count);
    const off = new Uint32Array(count.length + 1);
    for (let f = 0; f < count.length; f++) off[f + 1] = off[f] + count[f];
    this.chunks.push({start: json.start, stop: json.stop, off: off, a: SC.decode(json.a),
                      b: SC.decode(json.b), way: SC.decode(json.way)});
    this.pending.delete(json.start);
    if (this.chunks.length > 24) this.chunks.shift();  // bounded: the oldest goes
  }
  chunk(k) {
    for (const c of this.chunks) if (k >= c.start && k < c.stop) return c;
    return null;
  }
  has(k) { return this.chunk(k) !== null; }
  // {a, b, way, lo, hi}: frame k's pairs are lo..hi-1 of the chunk's arrays, or null.
  frame(k) {
    const c = this.chunk(k);
    if (!c) return null;
    return {a: c.a, b: c.b, way: c.way, lo: c.off[k - c.start], hi: c.off[k - c.start + 1]};
  }
  // N_i in frame k, sorted node indices, or null when not loaded.
  neighbours(k, i) {
    const f = this.frame(k);
    if (!f) return null;
    const out = [];
    for (let p = f.lo; p < f.hi; p++) {
      if (f.a[p] === i && (f.way[p] & 1)) out.push(f.b[p]);
      else if (f.b[p] === i && (f.way[p] & 2)) out.push(f.a[p]);
    }
    return out.sort((u, v) => u - v);
  }
};

// True when the disk (cx, cy, r) comes strictly closer than r to the segment p-q: the float
// formula of docs/model.md section 3.3 (as swarmcomm.kernels.visual.segment_blocked).
SC.blocked = function (px, py, qx, qy, cx, cy, r) {
  const vx = qx - px, vy = qy - py, wx = cx - px, wy = cy - py;
  const l2 = vx * vx + vy * vy;
  let t = 0.0;
  if (l2 > 0.0) t = Math.min(Math.max((wx * vx + wy * vy) / l2, 0.0), 1.0);
  const ex = px + t * vx - cx, ey = py + t * vy - cy;
  return ex * ex + ey * ey < r * r;
};

// Agent i's lines of sight in frame k under the visual model (docs/model.md section 3.3):
// every node within d_vis and in the field of view (|angle| <= phi, 1e-9 tolerance) is
// `visible` or, when another disk (a body, an obstacle, the predator) blocks the segment,
// `occluded`. Disks are tried nearest first and only while they can reach the segment.
SC.sight = function (trial, k, i, dVis, phi) {
  const M = trial.M, K = trial.K, r = trial.r, p = trial.nodes, o = trial.occ;
  const base = k * M * 2;
  const px = p[base + 2 * i], py = p[base + 2 * i + 1];
  const h = trial.head[k * trial.N + i];
  const hx = Math.cos(h), hy = Math.sin(h), cphi = Math.cos(phi);
  const full = phi >= Math.PI, dv2 = dVis * dVis;
  // disks: nodes other than i, then occluders; sorted by their near edge seen from i
  const n = M - 1 + K;
  const dx = new Float64Array(n), dy = new Float64Array(n), rad = new Float64Array(n);
  const near = new Float64Array(n), node = new Int32Array(n);
  let m = 0;
  for (let j = 0; j < M; j++) {
    if (j === i) continue;
    dx[m] = p[base + 2 * j]; dy[m] = p[base + 2 * j + 1]; rad[m] = r; node[m] = j; m++;
  }
  for (let q = 0; q < K; q++) {
    const s = (k * K + q) * 3;
    if (!(o[s + 2] > 0)) continue;
    dx[m] = o[s]; dy[m] = o[s + 1]; rad[m] = o[s + 2]; node[m] = -1; m++;
  }
  for (let q = 0; q < m; q++) near[q] = Math.hypot(dx[q] - px, dy[q] - py) - rad[q];
  const order = Array.from({length: m}, (_, q) => q).sort((u, v) => near[u] - near[v]);
  const visible = [], occluded = [];
  for (let q = 0; q < m; q++) {
    const j = node[q];
    if (j < 0) continue;
    const qx = dx[q], qy = dy[q], ex = qx - px, ey = qy - py;
    const d2 = ex * ex + ey * ey;
    if (d2 > dv2) continue;
    const d = Math.sqrt(d2);
    if (!full && hx * ex + hy * ey < d * cphi - 1e-9 * d) continue;
    let hidden = false;
    for (let s = 0; s < m; s++) {
      const c = order[s];
      if (near[c] > d + 1e-9 * (d + 1)) break;  // it and the rest cannot reach the segment
      if (c === q) continue;
      if (SC.blocked(px, py, qx, qy, dx[c], dy[c], rad[c])) { hidden = true; break; }
    }
    (hidden ? occluded : visible).push(j);
  }
  visible.sort((u, v) => u - v);
  occluded.sort((u, v) => u - v);
  return {visible: visible, occluded: occluded};
};
