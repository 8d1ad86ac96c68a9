/**
 * The live dashboard of `motionbase drive`: the rig in 3D (scene3d.js, the report's renderer), stroke use,
 * telemetry health, loop statistics, the safety mode, and Pause / Park / E-stop.
 *
 * The run's token comes in the address's fragment (#token=…, printed on the terminal); it is kept in
 * sessionStorage and removed from the address bar, and sent only in the X-Motionbase-Token header of a
 * command and as the first message on the websocket /ws (never in a URL), after which states arrive on it
 * (about 30 per second).
 *
 * window.motionbaseDashboard (for tests and the curious): messages, lastState, connected, ended, view,
 * scene, commands (answers), rate() (messages per second over the last 2 s), command(name).
 */
(function () {
  "use strict";

  var TOKEN_KEY = "motionbase-dashboard-token";
  var api = {
    messages: 0,
    lastState: null,
    connected: false,
    ended: false,
    view: null,
    scene: null,
    commands: [],
    errors: [],
    times: [],
    token: null,
    rate: function () {
      var t = api.times;
      if (t.length < 2) return 0;
      return ((t.length - 1) * 1000) / (t[t.length - 1] - t[0]);
    },
    command: sendCommand,
  };
  window.motionbaseDashboard = api;

  function $(id) {
    return document.getElementById(id);
  }

  // ------------------------------------------------------------------ the token

  function readToken() {
    var m = /(?:^#|&)token=([^&]+)/.exec(location.hash);
    if (m) {
      try {
        sessionStorage.setItem(TOKEN_KEY, decodeURIComponent(m[1]));
      } catch (e) {
        /* storage refused: keep it in memory only */
      }
      api.token = decodeURIComponent(m[1]);
      history.replaceState(null, "", location.pathname + location.search); // out of the address bar
    } else {
      try {
        api.token = sessionStorage.getItem(TOKEN_KEY);
      } catch (e) {
        api.token = null;
      }
    }
    $("token-note").hidden = !!api.token;
  }

  // ------------------------------------------------------------------ formatting

  function fmt(x, digits) {
    return x === null || x === undefined || !isFinite(x) ? "–" : Number(x).toFixed(digits);
  }

  function count(x) {
    return x === null || x === undefined ? "–" : String(x);
  }

  function useColour(u) {
    if (window.MotionbaseScene && window.MotionbaseScene.useColour) return window.MotionbaseScene.useColour(u);
    var scale = (api.scene && api.scene.use_scale) || {
      stops: [
        [0, "#1a9850"],
        [0.5, "#fee08b"],
        [0.8, "#fc8d59"],
        [1, "#d73027"],
      ],
      beyond: "#7f0000",
    };
    if (!(u >= 0)) u = 0;
    if (u > 1) return scale.beyond;
    var s = scale.stops;
    for (var i = 1; i < s.length; i++) {
      if (u <= s[i][0]) {
        var f = (u - s[i - 1][0]) / (s[i][0] - s[i - 1][0]);
        var a = hex(s[i - 1][1]),
          b = hex(s[i][1]);
        return "rgb(" + [0, 1, 2].map(function (k) { return Math.round(a[k] + f * (b[k] - a[k])); }).join(",") + ")"; // prettier-ignore
      }
    }
    return s[s.length - 1][1];
  }

  function hex(c) {
    return [1, 3, 5].map(function (k) {
      return parseInt(c.slice(k, k + 2), 16);
    });
  }

  // ------------------------------------------------------------------ building the page

  var bars = [];

  function buildBars(live) {
    var box = $("bars");
    box.textContent = "";
    bars = live.names.map(function (name) {
      var label = document.createElement("span");
      label.textContent = name.replace("actuator ", "leg ");
      var bar = document.createElement("div");
      bar.className = "bar";
      var fill = document.createElement("div");
      bar.appendChild(fill);
      var pct = document.createElement("span");
      pct.className = "pct";
      var value = document.createElement("span");
      value.className = "value";
      [label, bar, pct, value].forEach(function (el) {
        box.appendChild(el);
      });
      return { fill: fill, pct: pct, value: value };
    });
  }

  function table(id, rows) {
    var body = $(id).tBodies[0];
    while (body.rows.length < rows.length) {
      var tr = body.insertRow();
      tr.insertCell();
      tr.insertCell();
    }
    rows.forEach(function (r, i) {
      body.rows[i].cells[0].textContent = r[0];
      body.rows[i].cells[1].textContent = r[1];
    });
  }

  // ------------------------------------------------------------------ a state

  function show(state) {
    var live = api.scene ? api.scene.live : null;
    var mode = $("mode");
    mode.textContent = state.started ? state.mode : "starting";
    mode.className = "badge mode-" + (state.started ? state.mode : "starting");
    $("paused").hidden = !state.paused;
    $("pause").textContent = state.paused ? "Resume" : "Pause";
    $("clock").textContent = state.started ? "t = " + fmt(state.t, 1) + " s" : "";
    if (state.started && state.frame) {
      if (api.view) api.view.showState(state.frame);
      var rotary = live && live.kind === "rotary";
      (state.use || []).forEach(function (u, j) {
        var b = bars[j];
        if (!b) return;
        b.fill.style.width = Math.min(100, 100 * u).toFixed(1) + "%";
        b.fill.style.background = useColour(u);
        b.pct.textContent = fmt(100 * u, 0) + " %";
        var v = state.values[j];
        b.value.textContent = rotary ? fmt((v * 180) / Math.PI, 1) + "°" : fmt(v * 1000, 1) + " mm";
      });
    }
    $("pose").textContent = state.pose_error ? "pose not solved (" + state.pose_error + "); the last one is drawn" : "";
    var tm = state.telemetry;
    table("telemetry", [
      ["rate (samples used)", fmt(tm.rate_hz, 1) + " Hz"],
      ["last packet age", fmt(tm.packet_age_ms, 0) + " ms"],
      ["samples used", count(tm.samples_used)],
      ["received / accepted", count(tm.received) + " / " + count(tm.accepted)],
      ["malformed", count(tm.malformed)],
      ["implausible", count(tm.implausible)],
      ["rejected: filtered, unconfirmed", count(tm.filtered) + ", " + count(tm.unconfirmed)],
      ["rejected: stale, out of order", count(tm.stale) + ", " + count(tm.out_of_order)],
    ]);
    var lp = state.loop;
    table("loop", [
      ["rate", live ? live.rate_hz + " Hz" : "–"],
      ["ticks", count(lp.ticks)],
      ["jitter p50 / p99", fmt(lp.jitter_p50_us, 0) + " / " + fmt(lp.jitter_p99_us, 0) + " µs"],
      ["jitter max", fmt(lp.jitter_max_us, 0) + " µs"],
      ["max period", fmt(lp.period_max_ms, 2) + " ms"],
      ["late / missed ticks", count(lp.late) + " / " + count(lp.missed)],
      ["safety flags", state.flags.length ? state.flags.join(", ") : "none"],
      ["pages connected", state.server ? state.server.clients : "–"],
    ]);
    if (state.ended && !api.ended) {
      api.ended = true;
      var box = $("ended");
      box.textContent =
        "run ended: " + (state.exit_reason || "stopped") + (state.parked ? " (parked)" : state.estopped ? " (e-stop)" : "");
      box.hidden = false;
      ["pause", "park", "estop"].forEach(function (id) {
        $(id).disabled = true;
      });
    }
  }

  // ------------------------------------------------------------------ the stream

  function connect() {
    var ws = new WebSocket((location.protocol === "https:" ? "wss://" : "ws://") + location.host + "/ws");
    ws.onopen = function () {
      ws.send(JSON.stringify({ token: api.token || "" })); // the server sends nothing before it
      api.connected = true;
      $("connection").textContent = "live";
      $("connection").className = "connection ok";
    };
    ws.onmessage = function (ev) {
      var state = JSON.parse(ev.data);
      api.messages += 1;
      api.lastState = state;
      var now = performance.now();
      api.times.push(now);
      while (api.times.length > 2 && now - api.times[0] > 2000) api.times.shift();
      show(state);
    };
    ws.onclose = function (ev) {
      api.connected = false;
      var c = $("connection");
      if (ev.code === 4403) {
        c.textContent = "no state without the token: open the address printed on the terminal";
        c.className = "connection lost";
        return;
      }
      c.textContent = api.ended ? "run ended" : "connection lost; retrying…";
      c.className = "connection" + (api.ended ? "" : " lost");
      if (!api.ended) setTimeout(connect, 1000);
    };
  }

  // ------------------------------------------------------------------ commands

  function sendCommand(name) {
    var result = $("command-result");
    if (!api.token) {
      result.textContent = "no token: open the address printed on the terminal";
      return Promise.resolve({ ok: false, error: "no token" });
    }
    result.textContent = name + "…";
    return fetch("/api/command", {
      method: "POST",
      headers: { "Content-Type": "application/json", "X-Motionbase-Token": api.token },
      body: JSON.stringify({ command: name }),
      cache: "no-store",
      credentials: "omit",
    })
      .then(function (r) {
        return r.json().then(function (body) {
          body.status = r.status;
          return body;
        });
      })
      .then(function (body) {
        api.commands.push(body);
        result.textContent = body.ok
          ? name + (body.acknowledged ? ": done" : ": sent (not acknowledged yet)")
          : name + " refused: " + body.error;
        return body;
      })
      .catch(function (err) {
        api.errors.push(String(err));
        result.textContent = name + " failed: " + err;
        return { ok: false, error: String(err) };
      });
  }

  function wire() {
    $("pause").addEventListener("click", function () {
      var s = api.lastState;
      sendCommand(s && s.paused ? "resume" : "pause");
    });
    $("park").addEventListener("click", function () {
      sendCommand("park");
    });
    $("estop").addEventListener("click", function () {
      sendCommand("estop");
    });
    Array.prototype.forEach.call(document.querySelectorAll("[data-camera]"), function (b) {
      b.addEventListener("click", function () {
        if (api.view) api.view.setCamera(b.getAttribute("data-camera"));
      });
    });
    $("magnify").addEventListener("change", function () {
      if (api.view) api.view.setMagnify(+$("magnify").value);
    });
  }

  function start() {
    readToken();
    wire();
    fetch("/scene.json", { cache: "no-store" })
      .then(function (r) {
        return r.json();
      })
      .then(function (scene) {
        api.scene = scene;
        $("rig-name").textContent = "— " + scene.live.rig + " at " + scene.live.rate_hz + " Hz";
        buildBars(scene.live);
        if (window.MotionbaseScene) {
          api.view = window.MotionbaseScene.create($("rig"), scene, { camera: "iso", frame: null });
        }
        connect();
      })
      .catch(function (err) {
        api.errors.push(String(err));
        $("connection").textContent = "could not load the rig: " + err;
      });
  }

  start();
})();
