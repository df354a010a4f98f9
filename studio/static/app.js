// shapestudio page. Every pixel shown comes from the server's renderer (render.Compositor);
// this script only builds controls, sends parameters and draws the RGBA it receives.
"use strict";
(() => {
  const $ = (id) => document.getElementById(id);
  // Previews in flight while dragging. One gives the lowest latency on a 2-core machine (the browser
  // needs the CPU too; see docs/shapestudio.md); ?inflight=2 lets a bigger machine pipeline.
  const query = new URLSearchParams(location.search);
  const MAX_INFLIGHT = Math.max(1, +query.get("inflight") || 1);
  // ?preview=raw sends previews as exact RGBA too (for measuring; see benchmarks/bench_studio.py)
  const PREVIEW_FORMAT = query.get("preview") === "raw" ? "raw" : "jpeg";
  // ?parts=0 sends every preview whole; ?level=N and ?budget=MS: see learn() below (for measuring)
  const PARTS = query.get("parts") !== "0";
  const LEVELS = 3;
  const PIN_LEVEL = query.has("level") ? Math.min(LEVELS - 1, Math.max(0, Math.round(+query.get("level")) || 0)) : null;
  const BUDGET = +query.get("budget") || 30;
  const tune = { level: PIN_LEVEL ?? 0, n: 0, ms: 0, fixed: 0, blocked: [], learned: false };
  const client = Math.random().toString(36).slice(2);
  const S = {                       // the page's state, exposed as window.studio for tests
    params: {}, defaults: {}, state: null, view: "composite",
    seq: 0, shownId: 0, shownSize: null, inflight: 0, pending: false, dragging: false, base: null, tune: null,
    errors: 0, lastError: null, renders: 0, history: [],
  };
  window.studio = S;
  S.tune = tune;

  // ---------- helpers ----------
  const fmt = (v, d = 3) => (Math.abs(v) >= 1000 ? v.toFixed(0) : Number(v).toFixed(d));
  function el(tag, attrs = {}, ...kids) {
    const e = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs)) {
      if (k === "class") e.className = v; else if (k.startsWith("on")) e.addEventListener(k.slice(2), v);
      else e.setAttribute(k, v);
    }
    for (const k of kids) e.append(k);
    return e;
  }
  // kind "render": cleared by the next picture drawn; "input" (a bad file): stays until dismissed or replaced
  let errorKind = null;
  function showError(msg, kind = "render") {
    S.errors += 1; S.lastError = msg; errorKind = kind;
    $("error-text").textContent = msg; $("error").hidden = false;
  }
  function clearError(kind) { if (!kind || kind === errorKind) { $("error").hidden = true; errorKind = null; } }
  $("error-close").onclick = () => clearError();
  function showNote(msg) { const n = $("note"); n.textContent = msg || ""; n.hidden = !msg; }
  async function postJSON(url, body) {
    return fetch(url, { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) });
  }
  async function errorOf(resp) {
    try { return (await resp.json()).error || resp.statusText; } catch (e) { return `${resp.status} ${resp.statusText}`; }
  }

  // ---------- rendering ----------
  // A preview (size "preview", while dragging) comes as a JPEG, decoded off the main thread by
  // createImageBitmap; the release (size "full") as the exact RGBA8 codes. A request stops counting as
  // in flight once its body has arrived, so the server renders the next one while this one decodes.
  // A preview is only the rectangle that changed since the last preview asked for ("base"; the server
  // keeps what it sent, studio/_delta.py): pictures are drawn in the order they arrive, and a part only
  // onto the very picture it was cut against, else it is dropped and the next preview comes whole.
  // Every stage is timed into S.history (render and encode from the server's headers).
  let drawing = Promise.resolve();
  function request(size) {
    const id = ++S.seq, t0 = performance.now(), view = S.view;
    const format = size === "preview" && PREVIEW_FORMAT === "jpeg" ? "jpeg" : "raw";
    const level = size === "preview" ? tune.level : 0;
    S.inflight += 1;
    let counted = true;
    const done = () => {
      if (!counted) return;
      counted = false; S.inflight -= 1;
      if (S.pending && S.inflight < MAX_INFLIGHT) { S.pending = false; request(S.dragging ? "preview" : "full"); }
    };
    const body = { id, client, params: S.params, view, size, format, level };
    // the base is the last preview asked for: received, or in flight (if the server has not sent that one
    // yet, it sends this one whole)
    if (size === "preview" && PARTS) body.base = S.base;
    S.base = size === "preview" && PARTS ? id : null;
    const unbase = () => { if (S.base === id) S.base = null; };   // this one will not be drawn
    postJSON("/api/render", body).then(async (resp) => {
      if (resp.status === 409) { unbase(); return; }       // superseded on the server: a newer one runs
      if (!resp.ok) { unbase(); showError(await errorOf(resp)); return; }
      const tHead = performance.now();
      const rect = resp.headers.get("X-Rect"), base = resp.headers.get("X-Base");
      const r = { id, size, format, view, level, w: +resp.headers.get("X-Width"), h: +resp.headers.get("X-Height"),
        rect: rect ? rect.split(",").map(Number) : null, base: base === null ? null : +base,
        render: +resp.headers.get("X-Render-Ms"), encode: +resp.headers.get("X-Encode-Ms"),
        range: resp.headers.get("X-Range"), t0, tHead };
      let picture = format === "jpeg" ? await resp.blob() : await resp.arrayBuffer();
      r.tBody = performance.now();
      done();
      if (id <= S.shownId) { unbase(); return; }           // stale: a newer picture is already shown
      if (format === "jpeg") {
        picture = picture.size ? createImageBitmap(picture, { colorSpaceConversion: "none", premultiplyAlpha: "none" })
          : null;                                          // an empty part: nothing changed
      }
      drawing = drawing.then(async () => draw(r, await picture)).catch((e) => showError(`a picture failed (${e.message})`));
    }).catch((e) => { unbase(); showError(`the server did not answer (${e.message})`); }).finally(done);
  }
  function draw(r, picture) {
    const tDecoded = performance.now(), cv = $("canvas"), g = cv.getContext("2d");
    const close = () => { if (picture && picture.close) picture.close(); };
    if (r.id <= S.shownId) { close(); return; }           // a newer one won while this one decoded
    if (r.rect) {
      if (r.base !== S.shownId || cv.width !== r.w || cv.height !== r.h) {  // not the picture it was cut against
        close(); if (S.base === r.id) S.base = null; return;
      }
      if (picture) g.drawImage(picture, r.rect[0], r.rect[1]);
    } else {
      if (cv.width !== r.w || cv.height !== r.h) { cv.width = r.w; cv.height = r.h; }
      if (r.format === "jpeg") g.drawImage(picture, 0, 0);
      else g.putImageData(new ImageData(new Uint8ClampedArray(picture), r.w, r.h), 0, 0);
    }
    close();
    const t = performance.now();
    S.shownId = r.id; S.shownSize = r.size; S.renders += 1;
    const part = r.rect ? r.rect[2] * r.rect[3] / (r.w * r.h) : 1;
    const h = { id: r.id, size: r.size, format: r.format, level: r.level, w: r.w, h: r.h, part, t, ms: t - r.t0,
      render: r.render, encode: r.encode, wait: r.tHead - r.t0 - r.render - r.encode, transfer: r.tBody - r.tHead,
      decode: tDecoded - r.tBody, draw: t - tDecoded };
    S.history.push(h);
    if (S.history.length > 2000) S.history.splice(0, 1000);
    if (r.size === "preview") learn(h); else guessLevel(h);
    clearError("render");
    legend(r.view, r.range);
    $("status").textContent = `${r.size} ${r.w}×${r.h} · ${Math.round(t - r.t0)} ms`;
  }
  // The preview level while dragging: 0 is --preview-pixels, each level halves the pixels (the picture is
  // drawn scaled up; the release is always full size). The page keeps the largest level whose moving
  // average from request to picture stays within BUDGET ms, and tries a larger one when the smaller's
  // time, its size-dependent part doubled, would fit in 0.8 BUDGET (not for 5 s after leaving it).
  // ?level=N pins a level; ?budget=MS sets the budget (default 30 ms: 30 previews/s with one in flight).
  function learn(h) {
    if (PIN_LEVEL !== null || h.level !== tune.level) return;
    tune.n += 1; tune.learned = true;
    if (tune.n <= 2) return;                               // the first pictures at a level build its caches
    const k = tune.n === 3 ? 1 : 0.3;
    tune.ms += k * (h.ms - tune.ms); tune.fixed += k * (Math.max(0, h.wait) - tune.fixed);
    if (tune.n < 6) return;
    if (tune.ms > BUDGET && tune.level < LEVELS - 1) {
      tune.blocked[tune.level] = h.t + 5000; setLevel(tune.level + 1);
    } else if (tune.level > 0 && h.t > (tune.blocked[tune.level - 1] || 0) &&
               tune.fixed + 2 * (tune.ms - tune.fixed) < 0.8 * BUDGET) setLevel(tune.level - 1);
  }
  function setLevel(level) { tune.level = level; tune.n = 0; tune.ms = 0; tune.fixed = 0; tune.learned = true; }
  // Before any preview was timed: start at the level that a full-size picture's time per pixel predicts.
  function guessLevel(h) {
    if (PIN_LEVEL !== null || tune.learned || !S.state.preview_levels) return;
    const perPixel = Math.max(0, h.ms - Math.max(0, h.wait)) / (h.w * h.h), bg = S.state.inputs.background;
    const fits = (f) => Math.max(0, h.wait) + perPixel * bg.width * bg.height * f * f <= 0.8 * BUDGET;
    const level = S.state.preview_levels.findIndex(fits);
    tune.level = level < 0 ? LEVELS - 1 : level;
  }
  // A parameter changed: preview while dragging, the full size otherwise (and on release).
  function update(live) {
    fitCanvas();
    drawFresnel(); drawEnvMarker();
    if (live) {
      if (S.inflight < MAX_INFLIGHT) request("preview"); else S.pending = true;
    } else { S.pending = false; request("full"); }
  }
  // The end of a gesture: one full-size render, however many release events (pointerup, change) arrive.
  let commitTimer = null;
  function commit() {
    S.dragging = false;
    if (commitTimer === null) commitTimer = setTimeout(() => { commitTimer = null; update(false); }, 20);
  }
  window.addEventListener("pointerup", () => { if (S.dragging) commit(); });
  S.settled = () => S.inflight === 0 && !S.pending && commitTimer === null && S.shownId === S.seq &&
    S.shownSize === "full";
  // The canvas keeps the background's box whatever size of picture it holds: a reduced preview
  // (213 rows for 427) must not change its height, or pointer positions would be read at another scale.
  function fitCanvas() {
    const bg = S.state && S.state.inputs.background;
    if (bg) Object.assign($("canvas").style, { width: `${bg.width}px`, aspectRatio: `${bg.width} / ${bg.height}` });
  }

  function legend(view, range) {
    const info = S.state.views[view];
    if (!info.colormap || !range) { $("legend").hidden = true; return; }
    const [lo, hi] = range.split(",").map(Number);
    const stops = S.state.colormaps[info.colormap].map(([p, c]) => `${c} ${p * 100}%`).join(",");
    $("legend-bar").style.background = `linear-gradient(to right, ${stops})`;
    $("legend-label").textContent = info.label;
    $("legend-lo").textContent = fmt(lo, 2) + (info.unit ? " " + info.unit : "");
    $("legend-hi").textContent = fmt(hi, 2) + (info.unit ? " " + info.unit : "");
    $("legend").hidden = false;
  }

  // ---------- controls ----------
  const KNOWN = new Set(["a", "ior", "alpha_g", "scale", "w", "gloss", "translucency", "adaptive_blur", "fresnel_lo",
    "fresnel_hi", "fresnel_t", "mirror", "no_reflection", "reflection", "env_distance", "env_center", "at", "edge",
    "tile", "linear", "allow_extreme", "lights", "style", "alpha_rgb", "specular", "shininess", "env_follows_light",
    "lights_only", "blend", "reflection_blend"]);
  const setters = {};               // name -> function refreshing the control from S.params

  function slider(box, name, label, min, max, step, { readout, title } = {}) {
    const range = el("input", { type: "range", min, max, step, id: `p-${name}`, "aria-label": label });
    const num = el("input", { type: "number", step: "any", id: `n-${name}`, "aria-label": label + " value" });
    const ro = el("span", { class: "readout" });
    const set = () => { range.value = S.params[name]; num.value = S.params[name]; if (readout) ro.textContent = readout(); };
    range.addEventListener("pointerdown", () => { S.dragging = true; });
    range.addEventListener("input", () => { S.params[name] = +range.value; num.value = range.value; if (readout) ro.textContent = readout(); update(true); });
    range.addEventListener("change", commit);
    num.addEventListener("change", () => { if (num.value === "" || isNaN(+num.value)) return set(); S.params[name] = +num.value; set(); update(false); });
    const row = el("div", { class: "row", title: title || "" }, el("label", { for: `p-${name}` }, label), range, num);
    box.append(row);
    if (readout) box.append(el("div", { class: "row" }, el("span"), ro));
    setters[name] = set;
    return { range, set };
  }
  function select(box, name, label, choices, onset) {
    const s = el("select", { id: `p-${name}` }, ...choices.map((c) => el("option", { value: c }, c)));
    s.addEventListener("change", () => { S.params[name] = s.value; if (onset) onset(); update(false); });
    box.append(el("div", { class: "row wide" }, el("label", { for: `p-${name}` }, label), s));
    setters[name] = () => { s.value = S.params[name]; };
  }
  function checkbox(box, name, label, onset) {
    const c = el("input", { type: "checkbox", id: `p-${name}` });
    c.addEventListener("change", () => { S.params[name] = c.checked; if (onset) onset(); update(false); });
    box.append(el("div", { class: "row wide" }, el("label", { for: `p-${name}` }, label), c));
    setters[name] = () => { c.checked = !!S.params[name]; };
  }
  function pair(box, name, label, step, integer) {
    const a = el("input", { type: "number", step, id: `p-${name}-0` }), b = el("input", { type: "number", step, id: `p-${name}-1` });
    const on = () => {
      const v = [+a.value, +b.value].map((x) => (integer ? Math.round(x) : x));
      if (v.some(isNaN)) return; S.params[name] = v; update(false);
    };
    a.addEventListener("change", on); b.addEventListener("change", on);
    box.append(el("div", { class: "row wide" }, el("label", {}, label), el("span", { class: "pair" }, a, " ", b)));
    setters[name] = () => { [a.value, b.value] = S.params[name]; };
  }

  function buildControls() {
    const r = $("refraction"), f = $("reflection"), l = $("layer"), fc = $("fresnel-controls");
    const aSlider = slider(r, "a", "a (index)", -1, 1, 0.001, {
      readout: () => `η = 2^a = ${fmt(Math.pow(2, S.params.a), 4)}`,
      title: "a = log2(η): 0.585 is glass, 0.4 water, 0 no refraction, < 0 leaving a denser medium" });
    const ior = el("input", { type: "number", step: "0.01", min: "0.01", id: "n-ior", "aria-label": "index of refraction" });
    ior.addEventListener("change", () => { if (+ior.value > 0) { S.params.a = Math.log2(+ior.value); refresh(); update(false); } });
    r.append(el("div", { class: "row" }, el("label", { for: "n-ior" }, "η (ior)"), el("span", { class: "readout" }, "sets a = log2 η"), ior));
    const setA = setters.a;
    setters.a = () => { setA(); ior.value = fmt(Math.pow(2, S.params.a), 4); };
    slider(r, "scale", "scale s", 0, 1, 0.005, { title: "displacement scale in layer shorter sides" });
    slider(r, "w", "w (flatten)", 0.01, 1, 0.01, { title: "normal flattening (plane reflection, Fresnel t = nz)" });
    slider(r, "translucency", "translucency", 0, 30, 0.1, { title: "background blur σ, pixels" });
    slider(r, "adaptive_blur", "adaptive blur", 0, 1, 0.005, { title: "extra blur σ per pixel of displacement" });
    select(r, "edge", "edge", S.state.choices.edge);
    checkbox(r, "allow_extreme", "allow |a| > 1", () => {
      const m = S.params.allow_extreme ? 3 : 1; aSlider.range.min = -m; aSlider.range.max = m;
      if (!S.params.allow_extreme) S.params.a = Math.max(-1, Math.min(1, S.params.a)); refresh();
    });

    const mode = el("select", { id: "p-mode" }, el("option", { value: "fresnel" }, "Fresnel blend"),
      el("option", { value: "mirror" }, "mirror (f = 1)"), el("option", { value: "none" }, "no reflection (f = 0)"));
    mode.addEventListener("change", () => {
      S.params.mirror = mode.value === "mirror"; S.params.no_reflection = mode.value === "none"; update(false);
    });
    f.append(el("div", { class: "row wide" }, el("label", { for: "p-mode" }, "weight f"), mode));
    setters.mirror = setters.no_reflection = () => { mode.value = S.params.mirror ? "mirror" : S.params.no_reflection ? "none" : "fresnel"; };
    select(f, "reflection", "lookup", S.state.choices.reflection);
    slider(f, "env_distance", "env distance", 0, 5, 0.01, { title: "plane mode: distance of the environment plane, layer shorter sides" });
    pair(f, "env_center", "env centre", "0.01", false);
    slider(f, "gloss", "gloss", 0, 30, 0.1, { title: "environment blur σ, environment pixels" });
    select(f, "reflection_blend", "reflection blend", S.state.choices.reflection_blend);  // docs/blend.md

    select(fc, "fresnel_t", "Fresnel t", S.state.choices.fresnel_t);
    const which = el("select", { id: "fresnel-curve" }, el("option", { value: "fresnel_hi" }, "f₊ (a = +1)"), el("option", { value: "fresnel_lo" }, "f₋ (a = −1)"));
    fc.append(el("div", { class: "row wide" }, el("label", { for: "fresnel-curve" }, "add points to"), which));
    const reset = el("button", { onclick: () => { S.params.fresnel_lo = S.defaults.fresnel_lo; S.params.fresnel_hi = S.defaults.fresnel_hi; update(false); } }, "reset curves");
    fc.append(el("div", { class: "row wide" }, el("span"), reset));
    S.addCurve = () => which.value;

    slider(l, "alpha_g", "global alpha", 0, 1, 0.01, { title: "opacity of the foreground" });
    pair(l, "at", "position x, y", "1", true);
    l.append(el("p", { class: "hint" }, "Drag the picture to move the layer."));
    checkbox(l, "tile", "tile");
    checkbox(l, "linear", "linear light");
    select(l, "blend", "blend mode", S.state.choices.blend);  // over what lies behind the layer (docs/blend.md)

    if ("lights" in S.defaults) buildShading();

    // parameters render/ may gain later: a generic control by the default's type
    const other = $("other");
    for (const [name, def] of Object.entries(S.defaults)) {
      if (KNOWN.has(name)) continue;
      $("other-box").hidden = false;
      if (S.state.choices[name]) select(other, name, name, S.state.choices[name]);
      else if (typeof def === "boolean") checkbox(other, name, name);
      else if (typeof def === "number") {
        const n = el("input", { type: "number", step: "any", id: `p-${name}` });
        n.addEventListener("change", () => { if (!isNaN(+n.value)) { S.params[name] = +n.value; update(false); } });
        other.append(el("div", { class: "row wide" }, el("label", { for: `p-${name}` }, name), n));
        setters[name] = () => { n.value = S.params[name]; };
      } else if (Array.isArray(def) && def.length === 2) pair(other, name, name, "any", false);
      else if (typeof def === "string" || def === null) {
        const t = el("input", { type: "text", id: `p-${name}` });
        t.addEventListener("change", () => { S.params[name] = t.value === "" ? null : t.value; update(false); });
        other.append(el("div", { class: "row wide" }, el("label", { for: `p-${name}` }, name), t));
        setters[name] = () => { t.value = S.params[name] ?? ""; };
      }
    }

    const bits = el("select", { id: "export-bits" }, el("option", { value: "8" }, "8 bit"), el("option", { value: "16" }, "16 bit"));
    bits.value = String(S.state.inputs.background.bits);
    const ex = $("export");
    ex.append(el("div", { class: "row wide" }, el("label", { for: "export-bits" }, "PNG depth"), bits));
    ex.append(el("div", { class: "row wide" }, el("span"), el("span", {},
      el("button", { id: "export-png", onclick: () => exportFile("png") }, "Export PNG"), " ",
      el("button", { id: "export-bundle", onclick: () => exportFile("bundle") }, "Export scene (zip)"))));
    ex.append(el("p", { class: "hint" }, "The zip holds scene.toml and its images: `shapecomp --scene scene.toml -o out.png` gives the exported PNG exactly."));

    const nav = $("views");
    for (const [name, info] of Object.entries(S.state.views)) {
      const input = el("input", { type: "radio", name: "view", value: name, id: `view-${name}` });
      if (name === S.view) input.checked = true;
      input.addEventListener("change", () => { S.view = name; update(false); });
      nav.append(el("label", { title: info.label }, input, " " + (name === "composite" ? "composite" : name)));
    }
  }
  function refresh() { for (const set of Object.values(setters)) set(); drawFresnel(); drawEnvMarker(); drawLights(); }

  // ---------- painted shading (docs/format.md §8): style, alpha control, specular, the lights ----------
  // A slider over a value that get() reads and put(v) writes (an element of a list parameter, say).
  function vslider(box, id, label, min, max, step, get, put, title) {
    const range = el("input", { type: "range", min, max, step, id: `p-${id}`, "aria-label": label });
    const num = el("input", { type: "number", step: "any", id: `n-${id}`, "aria-label": label + " value" });
    const set = () => { range.value = get(); num.value = +(+get()).toFixed(4); };
    range.addEventListener("pointerdown", () => { S.dragging = true; });
    range.addEventListener("input", () => { put(+range.value); num.value = range.value; update(true); });
    range.addEventListener("change", commit);
    num.addEventListener("change", () => { if (num.value === "" || isNaN(+num.value)) return set(); put(+num.value); set(); update(false); });
    box.append(el("div", { class: "row", title: title || "" }, el("label", { for: `p-${id}` }, label), range, num));
    set();
    return set;
  }
  const hex = (c) => "#" + c.map((v) => Math.round(Math.min(1, Math.max(0, v)) * 255).toString(16).padStart(2, "0")).join("");
  function buildShading() {
    $("shading-box").hidden = false;
    const box = $("shading");
    const setStyle = [0, 1].map((k) => vslider(box, `style-${k}`, k ? "style hi" : "style lo", -1, 1, 0.01,
      () => S.params.style[k], (v) => { const s = [...S.params.style]; s[k] = v; S.params.style = s; },
      "bright weight per light: clamp((n·l − lo)/(hi − lo), 0, 1); lo 0, hi 1 is Lambert"));
    setters.style = () => setStyle.forEach((f) => f());
    const setAlpha = [0, 1, 2].map((k) => vslider(box, `alpha_rgb-${k}`, `alpha ${"RGB"[k]}`, 0, 1, 0.01,
      () => S.params.alpha_rgb[k], (v) => { const a = [...S.params.alpha_rgb]; a[k] = v; S.params.alpha_rgb = a; },
      "opacity of the alpha-control image's red, green or blue region"));
    setters.alpha_rgb = () => setAlpha.forEach((f) => f());
    checkbox(box, "specular", "specular");
    slider(box, "shininess", "shininess", 1, 1000, 1, { title: "Phong exponent of the highlight" });
    slider(box, "env_follows_light", "env follows light", 0, 1, 0.01, { title: "gain g: the environment centre moves against light 0" });
    box.append(el("div", { id: "light-list" }));
    box.append(el("div", { class: "row wide" }, el("span"), el("span", {},
      el("button", { id: "add-light", onclick: addLight }, "add light"), " ",
      el("button", { id: "add-dir-light", onclick: () => addLight("directional") }, "add directional"))));
    box.append(el("p", { class: "hint" }, "Drag a light's ring on the picture; the wheel over it changes its height. " +
      "A directional light's square turns it: over the layer's centre it shines from the viewer, on the dashed " +
      "ring shown while dragging it comes from the side. " +
      "The \u201clights\u201d view shows the bright weight alone."));
    setters.lights = buildLightList;
  }
  function addLight(kind) {
    const bg = S.state.inputs.background, sh = S.state.inputs.shape, lights = [...(S.params.lights || [])];
    if (lights.length >= 16) { showError("at most 16 lights"); return; }
    if (kind === "directional") lights.push({ kind: "directional", direction: [1, 1, 1], colour: [1, 1, 1], intensity: 1 });
    else {
      const [x, y] = S.params.at;
      const at = [Math.min(bg.width - 1, Math.max(0, x + sh.width * 0.75)), Math.min(bg.height - 1, Math.max(0, y + sh.height * 0.25))];
      lights.push({ kind: "point", at: at.map(Math.round), height: 0.5, colour: [1, 1, 1], intensity: 1, decay: 0 });
    }
    S.params.lights = lights; buildLightList(); drawLights(); update(false);
  }
  function putLight(i, change) {
    const lights = S.params.lights.map((l) => ({ ...l }));
    Object.assign(lights[i], change); S.params.lights = lights;
  }
  function buildLightList() {
    const list = $("light-list");
    if (!list) return;
    list.textContent = "";
    (S.params.lights || []).forEach((light, i) => {
      const item = el("div", { class: "light", id: `light-${i}` });
      const colour = el("input", { type: "color", id: `light-${i}-colour`, value: hex(light.colour || [1, 1, 1]), "aria-label": `light ${i} colour` });
      colour.addEventListener("input", () => {
        const v = colour.value; putLight(i, { colour: [1, 3, 5].map((k) => parseInt(v.slice(k, k + 2), 16) / 255) });
        drawLights(); update(true); S.dragging = true;
      });
      colour.addEventListener("change", commit);
      const remove = el("button", { id: `light-${i}-remove`, title: "remove this light", onclick: () => {
        S.params.lights = S.params.lights.filter((_, k) => k !== i); buildLightList(); drawLights(); update(false);
      } }, "remove");
      item.append(el("div", { class: "row wide" }, el("label", {}, `light ${i} · ${light.kind}`), el("span", {}, colour, " ", remove)));
      const get = (key, dflt) => () => (S.params.lights[i][key] ?? dflt);
      const put = (key) => (v) => { putLight(i, { [key]: v }); drawLights(); };
      vslider(item, `light-${i}-intensity`, "intensity", 0, 4, 0.01, get("intensity", 1), put("intensity"));
      if (light.kind === "point") {
        vslider(item, `light-${i}-height`, "height", 0.01, 3, 0.01, get("height", 0.5), put("height"),
          "above the layer plane, in layer shorter sides (or the wheel over the light's ring)");
        vslider(item, `light-${i}-decay`, "decay", 0, 10, 0.01, get("decay", 0), put("decay"),
          "the light's weight is divided by 1 + decay·distance (layer shorter sides)");
      } else {
        ["x", "y", "z"].forEach((axis, k) => vslider(item, `light-${i}-dir-${axis}`, `direction ${axis}`, -1, 1, 0.01,
          () => S.params.lights[i].direction[k], (v) => {
            const d = [...S.params.lights[i].direction]; d[k] = v;
            if (d.some((c) => c !== 0)) putLight(i, { direction: d });
          }, "towards the light: x right, y up, z to the viewer"));
      }
      list.append(item);
    });
  }
  // One ring per point light over the picture, at its composite pixel; one square per directional light on
  // a dome over the layer: its centre is the direction (0, 0, 1) (from the viewer), the dome's rim, a circle
  // of half the layer's shorter side, the horizon (z = 0); the square sits at (x, y) of the unit direction.
  function dome() {
    const sh = S.state.inputs.shape, at = S.params.at;
    return { cx: at[0] + sh.width / 2, cy: at[1] + sh.height / 2, r: Math.min(sh.width, sh.height) / 2 };
  }
  function domePixel(direction) {
    const n = Math.hypot(...direction) || 1, [x, y, z] = direction.map((v) => v / n), d = dome();
    const k = z >= 0 ? 1 : 1 / (Math.hypot(x, y) || 1);   // from behind the layer: on the horizon
    return [d.cx + d.r * x * k, d.cy - d.r * y * k];
  }
  function domeDirection([col, row]) {
    const d = dome(), x = (col - d.cx) / d.r, y = (d.cy - row) / d.r, r = Math.hypot(x, y);
    const v = r <= 1 ? [x, y, Math.sqrt(1 - r * r)] : [x / r, y / r, 0];
    return v.map((c) => Math.round(c * 1e4) / 1e4 + 0);
  }
  S.domePixel = domePixel;
  function place(h, col, row, bg) {
    h.style.left = `${col / bg.width * 100}%`; h.style.top = `${row / bg.height * 100}%`;
  }
  function drawLights() {
    const wrap = $("canvas-wrap"), bg = S.state && S.state.inputs.background;
    if (!wrap || !bg) return;
    wrap.querySelectorAll(".light-handle, #light-dome").forEach((h) => h.remove());
    (S.params.lights || []).forEach((light, i) => {
      const point = light.kind === "point";
      const h = el("div", { class: point ? "light-handle" : "light-handle dir", id: `light-handle-${i}`,
        title: point ? `light ${i}: drag to move, wheel for height (${(+light.height).toFixed(2)})`
          : `light ${i}: drag over the layer to turn it (centre: from the viewer; the ring: the horizon)` }, String(i));
      if (point) place(h, light.at[0] + 0.5, light.at[1] + 0.5, bg); else place(h, ...domePixel(light.direction), bg);
      h.style.background = hex((light.colour || [1, 1, 1]).map((c) => c * 0.8));
      const d = point ? 14 + 10 * Math.min(3, Math.max(0, light.height)) : 18;
      h.style.width = h.style.height = `${d}px`; h.style.margin = `${-d / 2}px 0 0 ${-d / 2}px`;
      if (point) lightDrag(h, i); else dirDrag(h, i, bg);
      wrap.append(h);
    });
  }
  function dirDrag(h, i, bg) {
    let ring = null;
    h.addEventListener("pointerdown", (e) => {
      if (e.button !== 0) return;
      e.stopPropagation(); e.preventDefault();
      h.setPointerCapture(e.pointerId); S.dragging = true; h.dataset.drag = "1";
      const d = dome();                                     // the horizon, shown while turning the light
      ring = el("div", { id: "light-dome" });
      place(ring, d.cx, d.cy, bg);
      ring.style.width = `${2 * d.r / bg.width * 100}%`; ring.style.height = `${2 * d.r / bg.height * 100}%`;
      h.before(ring);
    });
    h.addEventListener("pointermove", (e) => {
      if (h.dataset.drag !== "1") return;
      const direction = domeDirection(canvasPixel(e)), old = S.params.lights[i].direction;
      if (direction.every((v, k) => v === old[k])) return;
      putLight(i, { direction });
      place(h, ...domePixel(direction), bg);
      update(true);
    });
    const end = () => {
      if (h.dataset.drag !== "1") return;
      h.dataset.drag = ""; if (ring) ring.remove();
      buildLightList(); drawLights(); commit();
    };
    h.addEventListener("pointerup", end); h.addEventListener("pointercancel", end);
  }
  S.lightHandle = (i) => { const r = $(`light-handle-${i}`).getBoundingClientRect(); return [r.left + r.width / 2, r.top + r.height / 2]; };
  let wheelTimer = null;
  function lightDrag(h, i) {
    h.addEventListener("pointerdown", (e) => {
      if (e.button !== 0) return;
      e.stopPropagation(); e.preventDefault();
      h.setPointerCapture(e.pointerId); S.dragging = true; h.dataset.drag = "1";
    });
    h.addEventListener("pointermove", (e) => {
      if (h.dataset.drag !== "1") return;
      const [col, row] = canvasPixel(e).map((v) => Math.round((v - 0.5) * 10) / 10);
      const at = S.params.lights[i].at;
      if (at[0] === col && at[1] === row) return;
      putLight(i, { at: [col, row] });
      place(h, col + 0.5, row + 0.5, S.state.inputs.background);
      update(true);
    });
    const end = () => { if (h.dataset.drag !== "1") return; h.dataset.drag = ""; drawLights(); commit(); };
    h.addEventListener("pointerup", end); h.addEventListener("pointercancel", end);
    h.addEventListener("wheel", (e) => {
      e.preventDefault();
      const height = Math.min(10, Math.max(0.01, (+S.params.lights[i].height || 0.5) * Math.exp(-e.deltaY * 0.001)));
      putLight(i, { height: Math.round(height * 1e4) / 1e4 });
      S.dragging = true; update(true);
      const set = setters.lights; clearTimeout(wheelTimer);
      wheelTimer = setTimeout(() => { set(); drawLights(); commit(); }, 250);
    }, { passive: false });
  }

  async function exportFile(kind) {
    const bits = +$("export-bits").value;
    const resp = await postJSON("/api/export", { params: S.params, bits, kind });
    if (!resp.ok) { showError(await errorOf(resp)); return; }
    const blob = await resp.blob();
    const name = (resp.headers.get("Content-Disposition") || "").match(/filename="([^"]+)"/)?.[1] || "export";
    const a = el("a", { href: URL.createObjectURL(blob), download: name });
    document.body.append(a); a.click(); a.remove();
    setTimeout(() => URL.revokeObjectURL(a.href), 10000);
  }

  // ---------- inputs: pickers, drag and drop ----------
  const SLOT_TITLES = { shape: "shape map", background: "background", environment: "environment",
    foreground: "foreground", gloss_map: "gloss map", dark: "dark painting", bright: "bright painting",
    alpha_control: "alpha control", back_map: "back map (snell)" };
  const OPTIONAL = new Set(["foreground", "gloss_map", "dark", "bright", "alpha_control", "back_map"]);
  function buildInputs() {
    const box = $("inputs");
    box.textContent = "";
    for (const slot of Object.keys(SLOT_TITLES)) {
      const info = S.state.inputs[slot];
      if (slot === "back_map" && !info) continue;  // shown once given (drop a file: "use as back map", or --back-map)
      const file = el("input", { type: "file", id: `file-${slot}`, accept: "image/*,.npy,.tif,.tiff" });
      file.addEventListener("change", () => { if (file.files[0]) upload(slot, file.files[0]); file.value = ""; });
      const thumb = el("div", { class: "thumb" + (slot === "environment" ? " env" : "") });
      if (info) thumb.append(el("img", { src: `/api/thumb/${slot}?g=${S.state.generation}`, alt: SLOT_TITLES[slot], draggable: "false" }));
      const actions = el("div", { class: "actions" }, el("label", { class: "btn", for: `file-${slot}` }, "replace…"));
      if (OPTIONAL.has(slot) && info) {
        actions.append(el("button", { id: `clear-${slot}`, onclick: () => clearSlot(slot) }, "remove"));
      }
      const tile = el("div", { class: "tile", id: `tile-${slot}` }, el("div", { class: "title" }, SLOT_TITLES[slot]), thumb,
        el("div", { class: "name", title: info ? info.name : "" }, info ? `${info.name} · ${info.width}×${info.height} · ${info.bits} bit` : "none"),
        actions, file);
      tile.addEventListener("dragover", (e) => { e.preventDefault(); e.stopPropagation(); tile.classList.add("dropping"); });
      tile.addEventListener("dragleave", () => tile.classList.remove("dropping"));
      tile.addEventListener("drop", (e) => {
        e.preventDefault(); e.stopPropagation(); tile.classList.remove("dropping");
        if (e.dataTransfer.files[0]) upload(slot, e.dataTransfer.files[0]);
      });
      box.append(tile);
      if (slot === "environment") { thumb.append(el("div", { id: "env-marker" })); envDrag(thumb); }
    }
    drawEnvMarker();
  }
  async function upload(slot, file) {
    if (file.size > S.state.max_upload) {
      showError(`${file.name}: ${(file.size / 2 ** 20).toFixed(1)} MB is more than the ${(S.state.max_upload / 2 ** 20).toFixed(0)} MB allowed`, "input");
      return;
    }
    $("status").textContent = `reading ${file.name}…`;
    let resp;
    try {
      resp = await fetch(`/api/upload?slot=${encodeURIComponent(slot)}&name=${encodeURIComponent(file.name)}`,
        { method: "POST", headers: { "Content-Type": "application/octet-stream" }, body: file });
    } catch (e) { showError(`${file.name}: the upload failed (${e.message})`, "input"); return; }
    if (!resp.ok) { showError(await errorOf(resp), "input"); $("status").textContent = "input unchanged"; return; }
    clearError("input");
    const state = await resp.json();
    showNote(state.note);
    applyState(state);
    update(false);
  }
  async function clearSlot(slot) {
    const resp = await fetch(`/api/clear?slot=${slot}`, { method: "POST", body: "" });
    if (!resp.ok) { showError(await errorOf(resp)); return; }
    applyState(await resp.json()); update(false);
  }
  function applyState(state) { S.state = state; buildInputs(); fitCanvas(); }

  const cv = $("canvas"), menu = $("drop-menu");
  let dropped = null;
  cv.addEventListener("dragover", (e) => { e.preventDefault(); cv.classList.add("dropping"); });
  cv.addEventListener("dragleave", () => cv.classList.remove("dropping"));
  cv.addEventListener("drop", (e) => {
    e.preventDefault(); cv.classList.remove("dropping");
    dropped = e.dataTransfer.files[0];
    if (!dropped) return;
    const r = $("stage").getBoundingClientRect();
    menu.style.left = `${e.clientX - r.left}px`; menu.style.top = `${e.clientY - r.top}px`;
    $("drop-name").textContent = dropped.name; menu.hidden = false;
  });
  menu.addEventListener("click", (e) => {
    const slot = e.target.dataset && e.target.dataset.slot;
    if (slot === undefined) return;
    menu.hidden = true;
    if (slot && dropped) upload(slot, dropped);
    dropped = null;
  });
  document.addEventListener("dragover", (e) => e.preventDefault());   // a missed drop never navigates away
  document.addEventListener("drop", (e) => e.preventDefault());

  // ---------- dragging the layer on the canvas, probing the map ----------
  function canvasPixel(e) {
    const bg = S.state.inputs.background, r = cv.getBoundingClientRect();
    return [(e.clientX - r.left) / r.width * bg.width, (e.clientY - r.top) / r.height * bg.height];
  }
  let drag = null;
  cv.addEventListener("pointerdown", (e) => {
    if (e.button !== 0) return;
    cv.setPointerCapture(e.pointerId);
    drag = { start: canvasPixel(e), at: [...S.params.at] }; S.dragging = true;
  });
  cv.addEventListener("pointermove", (e) => {
    if (!drag) { probe(e); return; }
    const p = canvasPixel(e);
    const at = [Math.round(drag.at[0] + p[0] - drag.start[0]), Math.round(drag.at[1] + p[1] - drag.start[1])];
    if (at[0] === S.params.at[0] && at[1] === S.params.at[1]) return;
    S.params.at = at; setters.at(); update(true);
  });
  const endDrag = () => { if (!drag) return; drag = null; drawLights(); commit(); };  // directional squares follow the layer
  cv.addEventListener("pointerup", endDrag);
  cv.addEventListener("pointercancel", endDrag);

  let probing = false, probeNext = null;
  async function probe(e) {
    const [col, row] = canvasPixel(e).map(Math.floor);
    if (probing) { probeNext = e; return; }
    probing = true;
    try {
      const resp = await postJSON("/api/probe", { params: S.params, col, row });
      if (resp.ok) {
        const v = await resp.json();
        $("probe").textContent = !v.inside ? `(${col}, ${row}): outside the layer` :
          `(${col}, ${row}) x=${fmt(v.x)} y=${fmt(v.y)} d=${fmt(v.d)} c=${fmt(v.c)} t=${fmt(v.t)} ` +
          `f=${fmt(v.f, 4)} offset=${fmt(v.offset, 2)} px`;
        S.probeValues = v;
      }
    } finally {
      probing = false;
      if (probeNext) { const n = probeNext; probeNext = null; probe(n); }
    }
  }

  // ---------- the environment centre, dragged on the thumbnail ----------
  function envDrag(thumb) {
    let on = false;
    const set = (e) => {
      const r = thumb.getBoundingClientRect();
      const u = (e.clientX - r.left) / r.width, v = 1 - (e.clientY - r.top) / r.height;
      S.params.env_center = [+(u - 0.5).toFixed(4), +(v - 0.5).toFixed(4)];
      setters.env_center(); update(true);
    };
    thumb.addEventListener("pointerdown", (e) => { on = true; S.dragging = true; thumb.setPointerCapture(e.pointerId); set(e); });
    thumb.addEventListener("pointermove", (e) => { if (on) set(e); });
    const end = () => { if (!on) return; on = false; commit(); };
    thumb.addEventListener("pointerup", end); thumb.addEventListener("pointercancel", end);
  }
  function drawEnvMarker() {
    const m = $("env-marker");
    if (!m || !S.params.env_center) return;
    const wrap = (x) => x - Math.floor(x);
    const [cx, cy] = S.params.env_center;
    m.style.left = `${wrap(0.5 + cx) * 100}%`; m.style.top = `${(1 - wrap(0.5 + cy)) * 100}%`;
  }

  // ---------- the Fresnel curve editor ----------
  const fcv = $("fresnel"), PAD = 18;
  const parseCurve = (s) => s.split(",").map((p) => p.split(":").map(Number));
  const curveText = (pts) => pts.map(([t, f]) => `${t}:${f}`).join(",");
  const toXY = ([t, f]) => [PAD + t * (fcv.width - 2 * PAD), fcv.height - PAD - f * (fcv.height - 2 * PAD)];
  const toTF = (x, y) => [(x - PAD) / (fcv.width - 2 * PAD), (fcv.height - PAD - y) / (fcv.height - 2 * PAD)];
  const interp = (pts, t) => {
    for (let k = 1; k < pts.length; k++) if (t <= pts[k][0]) {
      const [t0, f0] = pts[k - 1], [t1, f1] = pts[k];
      return f0 + (f1 - f0) * (t - t0) / (t1 - t0);
    }
    return pts[pts.length - 1][1];
  };
  let fresnelDrawn = null;
  function drawFresnel() {
    if (!S.params.fresnel_lo) return;
    const key = `${S.params.a}|${S.params.fresnel_lo}|${S.params.fresnel_hi}`;
    if (key === fresnelDrawn) return;                      // a light drag, say: the curves did not change
    fresnelDrawn = key;
    const g = fcv.getContext("2d"), W = fcv.width, H = fcv.height;
    g.clearRect(0, 0, W, H);
    g.strokeStyle = "#333"; g.lineWidth = 1; g.fillStyle = "#777"; g.font = "10px sans-serif";
    for (let i = 0; i <= 10; i++) {
      const [x] = toXY([i / 10, 0]), [, y] = toXY([0, i / 10]);
      g.beginPath(); g.moveTo(x, PAD); g.lineTo(x, H - PAD); g.moveTo(PAD, y); g.lineTo(W - PAD, y); g.stroke();
    }
    g.fillText("t →", W / 2 - 8, H - 4); g.fillText("f", 4, PAD);
    g.fillText("0", PAD - 3, H - 4); g.fillText("1", W - PAD - 3, H - 4);
    const lo = parseCurve(S.params.fresnel_lo), hi = parseCurve(S.params.fresnel_hi), a = S.params.a;
    // the blend's breakpoints are the union of both curves' (for drawing only; pixels come from render/)
    const ts = [...new Set([...lo, ...hi].map((p) => p[0]))].sort((p, q) => p - q);
    const mix = ts.map((t) => [t, Math.min(1, Math.max(0, (1 - a) / 2 * interp(lo, t) + (1 + a) / 2 * interp(hi, t)))]);
    const line = (pts, color, width) => {
      g.strokeStyle = color; g.lineWidth = width; g.beginPath();
      pts.forEach((p, i) => { const [x, y] = toXY(p); if (i) g.lineTo(x, y); else g.moveTo(x, y); }); g.stroke();
    };
    line(mix, "#ffffff", 2.5); line(lo, "#5aa0ff", 1.5); line(hi, "#ff7a5a", 1.5);
    for (const [pts, color] of [[lo, "#5aa0ff"], [hi, "#ff7a5a"]]) {
      g.fillStyle = color;
      for (const p of pts) { const [x, y] = toXY(p); g.beginPath(); g.arc(x, y, 4, 0, 2 * Math.PI); g.fill(); }
    }
    g.fillStyle = "#fff"; g.fillText(`a = ${fmt(a, 3)}`, W - 70, PAD - 5);
  }
  function fresnelXY(e) {
    const r = fcv.getBoundingClientRect();
    return [(e.clientX - r.left) * fcv.width / r.width, (e.clientY - r.top) * fcv.height / r.height];
  }
  function nearest(x, y) {
    let best = null;
    for (const name of ["fresnel_hi", "fresnel_lo"]) {
      parseCurve(S.params[name]).forEach((p, i) => {
        const [px, py] = toXY(p), d = Math.hypot(px - x, py - y);
        if (d <= 8 && (!best || d < best.d)) best = { name, i, d };
      });
    }
    return best;
  }
  // Page coordinates of a control point (for tests and tooling).
  S.fresnelPoint = (name, i) => {
    const r = fcv.getBoundingClientRect(), [x, y] = toXY(parseCurve(S.params[name])[i]);
    return [r.left + x * r.width / fcv.width, r.top + y * r.height / fcv.height];
  };
  const round4 = (v) => Math.round(v * 1e4) / 1e4;
  let fdrag = null;
  fcv.addEventListener("pointerdown", (e) => {
    if (e.button !== 0) return;
    const [x, y] = fresnelXY(e), hit = nearest(x, y);
    if (!hit) return;
    fdrag = hit; S.dragging = true; fcv.setPointerCapture(e.pointerId);
  });
  fcv.addEventListener("pointermove", (e) => {
    if (!fdrag) return;
    const pts = parseCurve(S.params[fdrag.name]), i = fdrag.i, [x, y] = fresnelXY(e);
    let [t, f] = toTF(x, y);
    f = round4(Math.min(1, Math.max(0, f)));
    if (i === 0) t = 0; else if (i === pts.length - 1) t = 1;
    else t = round4(Math.min(pts[i + 1][0] - 1e-3, Math.max(pts[i - 1][0] + 1e-3, t)));
    pts[i] = [t, f];
    S.params[fdrag.name] = curveText(pts); update(true);
  });
  const endF = () => { if (!fdrag) return; fdrag = null; commit(); };
  fcv.addEventListener("pointerup", endF); fcv.addEventListener("pointercancel", endF);
  function removePoint(hit) {
    const pts = parseCurve(S.params[hit.name]);
    if (hit.i === 0 || hit.i === pts.length - 1) return false;   // t = 0 and t = 1 stay
    pts.splice(hit.i, 1); S.params[hit.name] = curveText(pts); update(false); return true;
  }
  fcv.addEventListener("dblclick", (e) => {
    const [x, y] = fresnelXY(e), hit = nearest(x, y);
    if (hit) { removePoint(hit); return; }
    let [t, f] = toTF(x, y);
    if (t <= 0 || t >= 1) return;
    const name = S.addCurve(), pts = parseCurve(S.params[name]);
    t = round4(t); f = round4(Math.min(1, Math.max(0, f)));
    if (pts.some((p) => Math.abs(p[0] - t) < 1e-3)) return;
    pts.push([t, f]); pts.sort((p, q) => p[0] - q[0]);
    S.params[name] = curveText(pts); update(false);
  });
  fcv.addEventListener("contextmenu", (e) => {
    const [x, y] = fresnelXY(e), hit = nearest(x, y);
    if (hit) { e.preventDefault(); removePoint(hit); }
  });

  // ---------- start ----------
  async function start() {
    const resp = await fetch("/api/state");
    if (!resp.ok) { showError(await errorOf(resp)); return; }
    const state = await resp.json();
    S.defaults = state.defaults;
    S.params = { ...state.defaults, ...state.params };
    delete S.params.ior;                     // the page always sends a (η is shown beside it)
    S.state = state;
    buildControls(); buildInputs(); refresh(); fitCanvas();
    if (state.notes.length) showNote(state.notes.join(" "));
    update(false);
  }
  start().catch((e) => showError(`the page could not start (${e.message})`));
})();
