/* report.js: the report page's behaviour (motionbase/report/render.py embeds it after the data).
 *
 * The rig is drawn at once by scene3d.js (Canvas 2D, a few kB); plotly.js, needed only for the time series,
 * is embedded gzip + base64 and unpacked after the first paint (DecompressionStream: no network), with a
 * loading indicator over the plots meanwhile.  Playback runs on requestAnimationFrame: each animation frame
 * draws the nearest frame of the scene synchronously and moves the plots' time cursors in place (no plotly
 * redraw).  window.motionbaseReport is the page's small API, which the browser tests drive.
 */
(function () {
  "use strict";
  const $ = (id) => document.getElementById(id);
  const readJson = (id) => { const el = $(id); return el ? JSON.parse(el.textContent) : null; };
  const scene = readJson("mb-scene");
  // The plots' figure and plotly.js follow this script in the page (so that the rig is drawn before the
  // browser parses them): read them once the document is complete.
  let series = null;

  const state = { index: 0, playing: false, speed: 1, loop: false, t0: 0, wall0: 0, lastDrawn: -1, poses: 0 };
  const api = {
    ready: null, frameCount: 0, times: [], firstPaintMs: null, plotlyParsedMs: null, plotlyReadyMs: null,
    seek: () => undefined, seekTime: () => undefined, play: () => undefined, pause: () => undefined,
    idle: () => Promise.resolve(), index: () => state.index, playing: () => state.playing,
    drawnPoses: () => state.poses, camera: () => undefined, magnify: () => undefined, loop: () => state.loop,
    drawnLabels: () => [], view: null,
  };
  window.motionbaseReport = api;

  // ------------------------------------------------------------------ small helpers

  function bytesOf(b64) {
    if (Uint8Array.fromBase64) return Uint8Array.fromBase64(b64.trim());
    const bin = atob(b64.trim()), out = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
    return out;
  }
  // A typed-array spec ({dtype, bdata}) as a typed array; plain lists pass through.
  function typed(spec) {
    if (!spec || !spec.bdata) return spec;
    const buf = bytesOf(spec.bdata).buffer;
    return spec.dtype === "f8" ? new Float64Array(buf) : new Float32Array(buf);
  }
  function nearestIn(times, t) {
    let lo = 0, hi = times.length - 1;
    if (!(t > times[0])) return 0;
    if (t >= times[hi]) return hi;
    while (hi - lo > 1) { const mid = (lo + hi) >> 1; if (times[mid] <= t) lo = mid; else hi = mid; }
    return (t - times[lo] <= times[hi] - t) ? lo : hi;
  }

  // ------------------------------------------------------------------ the time cursors on the plots

  // Plotly.relayout of a shape recomputes every trace (slow with long runs), so the cursor's time goes
  // into the layout (a later redraw, zoom or resize draws it there) and the cursor lines already drawn
  // are moved in place: a handful of setAttribute calls per frame.  The lines are looked up again only
  // after plotly has drawn (zoom, resize).
  const cursor = { gd: null, n: 0, paths: null, t: 0 };
  function cursorPaths() {
    const gd = cursor.gd, full = gd._fullLayout, out = [];
    gd.querySelectorAll(".shapelayer path[data-index]").forEach((path) => {
      const i = Number(path.getAttribute("data-index"));
      if (!(i < cursor.n)) return;
      const shape = full.shapes[i];
      out.push({ path, xa: full[shape.xref.replace("x", "xaxis")], ya: full[shape.yref.split(" ")[0].replace("y", "yaxis")] });
    });
    return out;
  }
  function moveCursor(t) {
    cursor.t = t;
    if (!cursor.gd) return;
    const gd = cursor.gd, full = gd._fullLayout;
    for (let i = 0; i < cursor.n; i++) {
      gd.layout.shapes[i].x0 = gd.layout.shapes[i].x1 = t;
      full.shapes[i].x0 = full.shapes[i].x1 = t;
    }
    if (!cursor.paths) cursor.paths = cursorPaths();
    for (const c of cursor.paths) {
      const x = c.xa._offset + c.xa.l2p(t);
      c.path.setAttribute("d", "M" + x + "," + (c.ya._offset + c.ya._length) + "L" + x + "," + c.ya._offset);
    }
  }

  // ------------------------------------------------------------------ the rig and the playback

  let view = null, attitudeView = null, attitude = null, times = [], tEnd = 0;
  const segments = scene && scene.segments ? scene.segments : [];
  const slider = $("mb-slider"), timeLabel = $("mb-time"), segmentLabel = $("mb-segment");
  const playButton = $("mb-play"), loopButton = $("mb-loop"), speedSelect = $("mb-speed");
  const magnifySelect = $("mb-magnify");

  function segmentAt(t) {
    let name = "";
    for (const [t0, n] of segments) { if (t0 <= t + 1e-9) name = n; else break; }
    return name;
  }
  // Draw frame k: the rig, the attitude indicator, the slider, the time and the plots' cursors.
  function show(k) {
    if (!view) return;
    k = Math.max(0, Math.min(times.length - 1, k | 0));
    state.index = k;
    view.show(k);
    if (k !== state.lastDrawn) { state.poses += 1; state.lastDrawn = k; }
    if (attitudeView) attitudeView.draw(attitude[3 * k], attitude[3 * k + 1], attitude[3 * k + 2]);
    if (api.firstPaintMs === null) api.firstPaintMs = performance.now();
    slider.value = String(k);
    const t = times[k];
    timeLabel.textContent = "t = " + t.toFixed(2) + " s / " + tEnd.toFixed(1) + " s";
    if (segmentLabel && segments.length) segmentLabel.textContent = segmentAt(t);
    moveCursor(t);
  }
  function setPlayButton() {
    playButton.textContent = state.playing ? "❚❚ pause" : "▶ play";
    playButton.setAttribute("aria-pressed", String(state.playing));
  }
  function tick(now) {
    if (!state.playing) return;
    let t = state.t0 + (now - state.wall0) / 1000 * state.speed;
    if (t >= tEnd) {
      if (!state.loop || times.length < 2) { show(times.length - 1); pause(); return; }
      t = times[0] + ((t - times[0]) % (tEnd - times[0]));
      state.t0 = t;
      state.wall0 = now;
    }
    const k = nearestIn(times, t);
    if (k !== state.index) show(k);
    requestAnimationFrame(tick);
  }
  // Restart the clock from the frame shown (after a speed change, a seek or a wrap).
  function restartClock() { state.t0 = times[state.index]; state.wall0 = performance.now(); }
  function play() {
    if (state.playing || !view) return;
    if (state.index >= times.length - 1) show(0);
    state.playing = true;
    restartClock();
    setPlayButton();
    requestAnimationFrame(tick);
  }
  function pause() { state.playing = false; setPlayButton(); }
  function seek(k) { pause(); show(k); return Promise.resolve(); }
  function setLoop(on) {
    state.loop = !!on;
    loopButton.classList.toggle("on", state.loop);
    loopButton.setAttribute("aria-pressed", String(state.loop));
    return state.loop;
  }
  function setCamera(name) {
    view.setCamera(name);
    document.querySelectorAll("[data-camera]").forEach((b) => {
      const on = b.getAttribute("data-camera") === name;
      b.classList.toggle("on", on);
      b.setAttribute("aria-pressed", String(on));
    });
    return name;
  }
  function setMagnify(m) {
    view.setMagnify(Number(m));
    magnifySelect.value = String(m);
    return Number(m);
  }

  function startRig() {
    const canvas = $("mb-rig");
    times = Array.from(typed(scene.frames.t));
    tEnd = times[times.length - 1];
    view = MotionbaseScene.create(canvas, scene, { camera: "iso", frame: null });
    if (scene.frames.attitude && $("mb-attitude") && window.MotionbaseAttitude) {
      attitude = typed(scene.frames.attitude);
      attitudeView = MotionbaseAttitude.create($("mb-attitude"));
    }
    Object.assign(api, {
      view, frameCount: times.length, times, seek, seekTime: (t) => seek(nearestIn(times, t)), play, pause,
      camera: setCamera, magnify: setMagnify, loop: (on) => (on === undefined ? state.loop : setLoop(on)), drawnLabels: () => view.drawnLabels(),
    });
    slider.max = String(times.length - 1);
    slider.addEventListener("input", () => { pause(); show(Number(slider.value)); });
    playButton.addEventListener("click", () => (state.playing ? pause() : play()));
    $("mb-back").addEventListener("click", () => seek(state.index - 1));
    $("mb-forward").addEventListener("click", () => seek(state.index + 1));
    loopButton.addEventListener("click", () => setLoop(!state.loop));
    speedSelect.addEventListener("change", () => { state.speed = Number(speedSelect.value); if (state.playing) restartClock(); });
    magnifySelect.addEventListener("change", () => setMagnify(magnifySelect.value));
    document.querySelectorAll("[data-camera]").forEach((b) => b.addEventListener("click", () => setCamera(b.getAttribute("data-camera"))));
    document.addEventListener("keydown", (e) => {
      const tag = e.target && e.target.tagName;
      if (tag === "SELECT" || tag === "TEXTAREA" || (tag === "INPUT" && e.target !== slider)) return;
      if (e.code === "Space") { e.preventDefault(); state.playing ? pause() : play(); }
      else if (e.code === "ArrowRight" && e.target !== slider) { e.preventDefault(); seek(state.index + 1); }
      else if (e.code === "ArrowLeft" && e.target !== slider) { e.preventDefault(); seek(state.index - 1); }
    });
    show(0);
  }

  // ------------------------------------------------------------------ plotly, after the first paint

  // Unpack the embedded plotly.js and run it as an inline script (the same as if it were in the page).
  async function loadPlotly() {
    const el = $("mb-plotly-gz");
    const packed = new Blob([bytesOf(el.textContent)]);
    el.textContent = ""; // the base64 text is no longer needed
    const code = await new Response(packed.stream().pipeThrough(new DecompressionStream("gzip"))).text();
    const script = document.createElement("script");
    script.text = code;
    document.head.appendChild(script);
    return window.Plotly;
  }
  // After a zoom in time, fit each y axis to the data inside the window (plotly keeps the y range of the
  // whole run, which leaves a short event a flat line); a reset (double-click) fits the whole run again.
  function fitY(gd, ev) {
    const keys = Object.keys(ev || {});
    if (!keys.some((k) => /^xaxis\d*\.(range|autorange)/.test(k))) return;
    const full = gd._fullLayout, update = {};
    const byAxis = {};
    gd._fullData.forEach((d) => { if (d.visible === true) (byAxis[d.yaxis] = byAxis[d.yaxis] || []).push(d); });
    for (const [ya, traces] of Object.entries(byAxis)) {
      const name = ya.replace("y", "yaxis");
      const xr = full[name.replace("y", "x")] ? full[name.replace("y", "x")].range : full.xaxis.range;
      let lo = Infinity, hi = -Infinity;
      for (const d of traces) {
        const y = d.y, n = y ? y.length : 0;
        for (let i = 0; i < n; i++) {
          const x = d.x ? d.x[i] : d.x0 + i * d.dx;
          if (x < xr[0] || x > xr[1]) continue;
          const v = y[i];
          if (v < lo) lo = v;
          if (v > hi) hi = v;
        }
      }
      if (!(hi >= lo)) continue;
      const pad = (hi - lo) * 0.06 || Math.abs(hi) * 0.06 || 1;
      update[name + ".range"] = [lo - pad, hi + pad];
    }
    Plotly.relayout(gd, update);
  }
  async function startPlots() {
    const gd = $("mb-series"), loading = $("mb-plots-loading");
    series = readJson("mb-series-figure");
    // Typed-array specs decoded once here: plotly.js would decode them again on every relayout.
    for (const trace of series.data) {
      for (const key of ["x", "y"]) { if (trace[key] && trace[key].bdata) trace[key] = typed(trace[key]); }
    }
    const Plotly = await loadPlotly();
    api.plotlyParsedMs = performance.now(); // plotly.js unpacked and run; the plots drawn by plotlyReadyMs
    await Plotly.newPlot(gd, series.data, series.layout, series.config);
    cursor.gd = gd;
    cursor.n = series.meta.cursor_shapes;
    gd.on("plotly_afterplot", () => { cursor.paths = null; moveCursor(cursor.t); });
    gd.on("plotly_relayout", (ev) => fitY(gd, ev));
    gd.on("plotly_click", (ev) => { if (ev.points && ev.points.length && view) api.seekTime(ev.points[0].x); });
    moveCursor(view ? times[state.index] : series.layout.xaxis.range[0]);
    if (loading) loading.remove();
    api.plotlyReadyMs = performance.now();
  }
  // After the first paint: the document parsed, the next animation frame, then a task (the rig on screen first).
  const parsed = () => new Promise((resolve) => {
    if (document.readyState !== "loading") resolve();
    else document.addEventListener("DOMContentLoaded", () => resolve(), { once: true });
  });
  const afterPaint = () => new Promise((resolve) => requestAnimationFrame(() => setTimeout(resolve, 0)));

  if (scene) startRig();
  const plots = $("mb-series") ? parsed().then(afterPaint).then(startPlots) : Promise.resolve();
  api.ready = plots.then(() => true, (err) => {
    const loading = $("mb-plots-loading");
    if (loading) loading.textContent = "The plots could not be drawn: " + err;
    throw err;
  });
})();
