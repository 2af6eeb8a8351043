// swarmcomm view: the page's state, controls and playback. In server mode every parameter
// change asks /api/run for a new trial (the newest request supersedes the others, on the page
// and on the server) and links come from /api/links in chunks as the page plays; a
// self-contained file carries its trial and the trial model's links, and makes no request.
// window.viewer exposes the state (frame, selected agent, its highlighted N_i ...) to tests.
"use strict";

(function () {
  const boot = JSON.parse(document.getElementById("boot").textContent);
  const $ = (id) => document.getElementById(id);
  const canvas = $("canvas");
  const ctx = canvas.getContext("2d", {alpha: false});
  const view = new SC.View();
  const CHUNK = 16;  // frames of links per request
  // the server answers /api/ only with its session's token, which it wrote into this page
  const API = {headers: {"X-Swarmcomm-Token": boot.token || ""}};
  const state = {
    mode: boot.mode, frame: 0, t: 0, playing: false, speed: 30, loop: true,
    n: 0, drawn: 0, pairs: 0, selected: -1, highlighted: [], occluded: [], visible: [],
    focus: null, run: null, trials: 0, error: "", running: false, fps: 0, drawMs: 0,
    draws: 0, shown: {}, params: Object.assign({}, boot.params), requests: 0, info: [],
  };
  let trial = null;
  let links = {};
  let dirty = true;
  let fitted = null;
  let seq = 0;
  let controller = null;
  let debounce = null;

  // ------------------------------------------------------------------ trial and links
  function setTrial(json) {
    trial = new SC.Trial(json);
    links = {};
    for (const [model, chunk] of Object.entries(json.links || {})) {
      links[model] = new SC.Links(model);
      links[model].add(chunk);
    }
    state.run = json.run;
    state.n = trial.N;
    state.trials += 1;
    state.frame = Math.min(state.frame, trial.T - 1);
    if (state.shownFor !== json.model) {  // a new model: show its links only
      state.shown = {};
      state.shown[json.model] = true;
      state.shownFor = json.model;
      state.focus = json.model;
    }
    if (state.selected >= trial.N) state.selected = -1;
    const key = json.task + "/" + json.arena.join("x");
    if (fitted !== key) { view.fit(json.view); fitted = key; }
    state.params.steps = json.steps;
    $("steps").value = json.steps;
    $("time").max = trial.T - 1;
    $("time").value = state.frame;
    buildLinkControls();
    buildLegend();
    buildMetrics();
    $("summary").textContent = `${json.N} agents · ${json.steps} iterations · ` +
      `${trial.T} frames` + (json.stride > 1 ? ` (every ${json.stride} iterations)` : "") +
      (json.run ? ` · run ${json.run}` : "");
    dirty = true;
    requestLinks();
  }

  function availableModels() {
    if (!trial) return [];
    return state.mode === "server" ? trial.json.models : Object.keys(trial.json.links);
  }

  function requestLinks() {
    if (!trial || state.mode !== "server") return;
    for (const model of Object.keys(state.shown).concat([state.focus])) {
      if (!model || !(state.shown[model] || (model === state.focus && state.selected >= 0))) continue;
      if (!links[model]) links[model] = new SC.Links(model);
      const store = links[model];
      const first = Math.floor(state.frame / CHUNK) * CHUNK;
      for (const start of [first, first + CHUNK, first + 2 * CHUNK]) {
        if (start >= trial.T || store.has(start) || store.pending.has(start)) continue;
        store.pending.add(start);
        const stop = Math.min(start + CHUNK, trial.T);
        const run = trial.run;
        const url = `api/links?run=${encodeURIComponent(run)}&model=${encodeURIComponent(model)}` +
          `&start=${start}&stop=${stop}`;
        fetch(url, API).then((r) => r.ok ? r.json() : Promise.reject(r.status)).then((json) => {
          if (trial && trial.run === run && links[model] === store) {
            store.add(json);
            dirty = true;
          }
        }).catch(() => store.pending.delete(start));
      }
    }
  }

  // ------------------------------------------------------------------ the clicked agent
  function updateSelection() {
    const i = state.selected;
    if (!trial || i < 0) {
      state.highlighted = []; state.occluded = []; state.visible = [];
      state.info = ["Click an agent to show its N_i and its occluded lines of sight; click " +
                    "empty space to clear."];
      return;
    }
    const k = state.frame, model = state.focus;
    const store = links[model];
    const nb = store ? store.neighbours(k, i) : null;
    const sight = SC.sight(trial, k, i, trial.json.d_vis, trial.json.phi);
    state.highlighted = nb === null ? null : nb;
    state.occluded = sight.occluded;
    state.visible = sight.visible;
    const list = (xs) => xs.length > 24 ? xs.slice(0, 24).join(", ") + ", …" : xs.join(", ");
    const name = (j) => j >= trial.N ? "the " + trial.json.body_name : j;
    const lines = [
      `agent ${i} at (${trial.x(k, i).toFixed(1)}, ${trial.y(k, i).toFixed(1)}) px, t = ${trial.t[k]}`,
      nb === null ? `N_i under ${model}: loading…` :
        `N_i under ${model}: ${nb.length} node${nb.length === 1 ? "" : "s"}` +
        (nb.length ? ` (${list(nb.map(name))})` : ""),
      `occluded lines of sight (visual rule: within d_vis = ${trial.json.d_vis.toFixed(0)} px ` +
        `and phi = ${trial.json.phi.toFixed(2)} rad, blocked by a body): ${sight.occluded.length}`];
    state.info = lines;
  }

  function select(i) {
    state.selected = i;
    requestLinks();
    dirty = true;
  }

  // ------------------------------------------------------------------ drawing
  function resize() {
    const rect = canvas.parentElement.getBoundingClientRect();
    const dpr = window.devicePixelRatio || 1;
    const w = Math.max(100, Math.floor(rect.width)), h = Math.max(100, Math.floor(rect.height));
    canvas.width = Math.floor(w * dpr); canvas.height = Math.floor(h * dpr);
    canvas.style.width = w + "px"; canvas.style.height = h + "px";
    const first = view.w <= 1;
    view.resize(w, h);
    if (first && trial) view.fit(trial.json.view);
    dirty = true;
  }

  function draw() {
    if (!trial) return;
    const t0 = performance.now();
    const k = state.frame;
    updateSelection();
    const shown = [];
    for (const model of availableModels()) {
      if (!state.shown[model]) continue;
      const store = links[model];
      shown.push({colour: trial.json.model_colours[model], frame: store ? store.frame(k) : null,
                  other: model !== trial.json.model});
    }
    const dpr = window.devicePixelRatio || 1;
    const focusColour = state.focus === trial.json.model ? trial.json.style.focus :
      trial.json.model_colours[state.focus];
    const out = SC.drawFrame(ctx, dpr, trial, k, view, {
      links: shown, selected: state.selected, neighbours: state.highlighted || [],
      occluded: state.occluded, focus: focusColour});
    state.drawn = out.agents; state.pairs = out.pairs; state.t = trial.t[k]; state.draws += 1;
    // the labels around the canvas: every frame when paused, ten times a second when playing
    // (updating them costs the page more than drawing a thousand agents)
    const now = performance.now();
    if (!state.playing || now - labelled > 100) {
      labelled = now;
      $("title").textContent = trial.title(k);
      $("time-label").textContent = `t = ${trial.t[k]} · frame ${k + 1} / ${trial.T}`;
      $("time").value = k;
      canvas.dataset.frame = k;
      canvas.dataset.agents = out.agents;
      canvas.dataset.selected = state.selected;
      canvas.dataset.highlighted = (state.highlighted || []).join(",");
      const info = $("agent-info"), text = state.info.join("\n");
      if (info.dataset.text !== text) {
        info.dataset.text = text;
        info.replaceChildren(...state.info.map((line) => {
          const p = document.createElement("p");
          p.textContent = line;
          return p;
        }));
      }
    }
    recent.push(performance.now() - t0);  // the mean of the last 30 frames
    if (recent.length > 30) recent.shift();
    state.drawMs = recent.reduce((u, v) => u + v, 0) / recent.length;
  }

  const recent = [];
  let labelled = 0;
  let last = 0, fpsCount = 0, fpsSince = 0;
  function tick(now) {
    if (trial && state.playing) {
      const max = state.speed <= 0;
      if (max || now - last >= 1000 / state.speed - 1) {
        last = now;
        let k = state.frame + 1;
        if (k >= trial.T) {
          if (state.loop) k = 0; else { k = trial.T - 1; setPlaying(false); }
        }
        if (k !== state.frame) { state.frame = k; dirty = true; requestLinks(); }
      }
    }
    if (dirty) { dirty = false; draw(); fpsCount += 1; }
    if (now - fpsSince >= 1000) {
      state.fps = fpsCount * 1000 / (now - fpsSince || 1);
      fpsCount = 0; fpsSince = now;
      $("perf").textContent = !state.draws ? "" : (state.playing ?
        `${state.fps.toFixed(0)} frames/s · ` : "") + `${state.drawMs.toFixed(1)} ms to draw a frame`;
    }
    requestAnimationFrame(tick);
  }

  // ------------------------------------------------------------------ playback controls
  function setPlaying(on) {
    state.playing = on;
    dirty = true;  // the labels catch up
    $("play").textContent = on ? "❚❚ Pause" : "▶ Play";
    $("play").setAttribute("aria-pressed", on ? "true" : "false");
  }
  function step(d) {
    if (!trial) return;
    setPlaying(false);
    state.frame = Math.max(0, Math.min(trial.T - 1, state.frame + d));
    dirty = true; requestLinks();
  }
  $("play").addEventListener("click", () => setPlaying(!state.playing));
  $("back").addEventListener("click", () => step(-1));
  $("fwd").addEventListener("click", () => step(1));
  $("time").addEventListener("input", (e) => {
    state.frame = Number(e.target.value); dirty = true; requestLinks();
  });
  $("speed").addEventListener("change", (e) => { state.speed = Number(e.target.value); });
  $("loop").addEventListener("change", (e) => { state.loop = e.target.checked; });
  $("fit").addEventListener("click", () => { if (trial) { view.fit(trial.json.view); dirty = true; } });
  $("whole").addEventListener("click", () => {
    if (trial) { const [w, h] = trial.json.arena; view.fit([0, w, 0, h]); dirty = true; }
  });
  document.addEventListener("keydown", (e) => {
    if (e.target.tagName === "INPUT" || e.target.tagName === "SELECT") return;
    if (e.key === " ") { e.preventDefault(); setPlaying(!state.playing); }
    else if (e.key === "ArrowRight") step(1);
    else if (e.key === "ArrowLeft") step(-1);
  });

  // canvas: wheel zooms at the cursor, drag pans, a click picks the nearest agent
  let drag = null;
  canvas.addEventListener("wheel", (e) => {
    e.preventDefault();
    const r = canvas.getBoundingClientRect();
    view.zoom(Math.exp(-e.deltaY * 0.0015), e.clientX - r.left, e.clientY - r.top);
    dirty = true;
  }, {passive: false});
  canvas.addEventListener("mousedown", (e) => { drag = {x: e.clientX, y: e.clientY, moved: false}; });
  window.addEventListener("mousemove", (e) => {
    if (!drag) return;
    const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    if (Math.abs(dx) + Math.abs(dy) > 3) drag.moved = true;
    if (drag.moved) {
      view.cx -= dx / view.scale; view.cy += dy / view.scale;
      drag.x = e.clientX; drag.y = e.clientY; dirty = true;
    }
  });
  window.addEventListener("mouseup", (e) => {
    if (!drag) return;
    const moved = drag.moved;
    drag = null;
    if (moved || !trial || e.target !== canvas) return;
    const r = canvas.getBoundingClientRect();
    const [x, y] = view.toWorld(e.clientX - r.left, e.clientY - r.top);
    select(trial.nearest(state.frame, x, y, Math.max(trial.r, 8 / view.scale)));
  });

  // ------------------------------------------------------------------ side panel
  function buildLinkControls() {
    const box = $("link-models");
    box.innerHTML = "";
    const focus = $("focus");
    focus.innerHTML = "";
    const models = trial.json.models;
    const have = availableModels();
    for (const model of models) {
      const ok = have.includes(model);
      const label = document.createElement("label");
      label.className = "check";
      const cb = document.createElement("input");
      cb.type = "checkbox"; cb.id = "links-" + model; cb.checked = !!state.shown[model];
      cb.disabled = !ok;
      cb.addEventListener("change", () => {
        state.shown[model] = cb.checked; requestLinks(); dirty = true;
      });
      const dot = document.createElement("span");
      dot.className = "dot"; dot.style.background = trial.json.model_colours[model];
      label.append(cb, dot, document.createTextNode(model + (model === trial.json.model ? " (the trial's)" : "")));
      if (!ok) label.title = "served mode only: run `swarmcomm view`";
      box.appendChild(label);
      if (ok) {
        const o = document.createElement("option");
        o.value = model; o.textContent = model;
        focus.appendChild(o);
      }
    }
    focus.value = state.focus;
  }
  $("focus").addEventListener("change", (e) => {
    state.focus = e.target.value;
    updateSelection();  // never the old model's N_i beside the new focus, not even until the next draw
    requestLinks();
    dirty = true;
  });

  function buildLegend() {
    const box = $("legend");
    box.innerHTML = "";
    for (const entry of trial.json.legend) {
      const row = document.createElement("div");
      row.className = "legend-row";
      const text = document.createElement("span");
      text.textContent = entry.label;
      row.append(SC.swatch(entry), text);
      box.appendChild(row);
    }
  }

  function buildMetrics() {
    const box = $("metrics");
    box.innerHTML = "";
    const m = trial.json.metrics, primary = trial.json.primary;
    const names = Object.keys(m).sort((a, b) => (b === primary) - (a === primary));
    for (const name of names) {
      const v = m[name];
      const row = document.createElement("div");
      row.className = "metric" + (name === primary ? " primary" : "");
      row.textContent = `${name} = ${v === null ? "–" : Number(v).toPrecision(4)}` +
        (name === primary ? " (primary)" : "");
      box.appendChild(row);
    }
  }

  function buildTrialControls() {
    const task = $("task"), model = $("model");
    for (const name of boot.tasks) task.add(new Option(name, name));
    for (const name of boot.models) model.add(new Option(name, name));
    task.value = state.params.task; model.value = state.params.model;
    $("seed").value = state.params.seed; $("steps").value = state.params.steps;
    const box = $("sliders");
    for (const s of boot.sliders) {
      const row = document.createElement("label");
      row.className = "slider"; row.title = s.help;
      const name = document.createElement("span");
      name.className = "name"; name.textContent = s.name;
      const input = document.createElement("input");
      input.type = "range"; input.id = "p-" + s.name;
      input.min = s.min; input.max = s.max; input.step = s.step; input.value = s.value;
      const value = document.createElement("span");
      const digits = String(s.step).includes(".") ? String(s.step).split(".")[1].length : 0;
      const show = (v) => Number(v).toFixed(digits);
      value.className = "value"; value.id = "v-" + s.name; value.textContent = show(s.value);
      input.addEventListener("input", () => {
        value.textContent = show(input.value);
        change(s.name, Number(input.value));
      });
      row.append(name, input, value);
      box.appendChild(row);
    }
    task.addEventListener("change", () => {
      delete state.params.steps;  // the new task's own trial length, unless set again
      change("task", task.value);
    });
    model.addEventListener("change", () => change("model", model.value));
    $("seed").addEventListener("change", () => change("seed", Number($("seed").value)));
    $("steps").addEventListener("change", () => change("steps", Number($("steps").value)));
    if (state.mode !== "server") {
      for (const el of document.querySelectorAll("#trial input, #trial select")) el.disabled = true;
      $("file-note").hidden = false;
    }
  }

  function change(name, value) {
    state.params[name] = value;
    if (state.mode !== "server") return;
    clearTimeout(debounce);
    debounce = setTimeout(rerun, 200);
  }

  function showError(text) {
    state.error = text;
    $("error").textContent = text;
    $("error").hidden = !text;
  }

  async function rerun() {
    const my = ++seq;
    if (controller) controller.abort();
    controller = new AbortController();
    state.running = true; state.requests += 1;
    $("busy").hidden = false; $("busy").textContent = "running…";
    const poll = setInterval(async () => {
      try {
        const s = await (await fetch("api/status", API)).json();
        if (my === seq && s.running) $("busy").textContent = `running… t = ${s.t} / ${s.steps}`;
      } catch (e) { /* the run's answer tells */ }
    }, 300);
    try {
      const r = await fetch("api/run", {method: "POST",
        headers: Object.assign({"Content-Type": "application/json"}, API.headers),
        body: JSON.stringify(state.params), signal: controller.signal});
      const json = await r.json();
      if (my !== seq) return;
      if (r.ok) { showError(""); setTrial(json); }
      else if (r.status !== 409) showError(json.error || `error ${r.status}`);
    } catch (e) {
      if (my === seq && e.name !== "AbortError") showError(String(e));
    } finally {
      clearInterval(poll);
      if (my === seq) { state.running = false; $("busy").hidden = true; }
    }
  }

  // ------------------------------------------------------------------ start
  window.viewer = {
    state: state, view: view,
    get trial() { return trial; },
    get links() { return links; },
    select: select,
    setFrame: (k) => { state.frame = k; dirty = true; requestLinks(); },
    play: () => setPlaying(true),
    pause: () => setPlaying(false),
    rerun: rerun,
    // client (page) coordinates of a point of the arena
    toClient: (x, y) => {
      const r = canvas.getBoundingClientRect();
      const [sx, sy] = view.toScreen(x, y);
      return [r.left + sx, r.top + sy];
    },
  };
  buildTrialControls();
  new ResizeObserver(resize).observe(canvas.parentElement);
  resize();
  if (boot.trial) setTrial(boot.trial);
  else rerun();
  requestAnimationFrame(tick);
})();
