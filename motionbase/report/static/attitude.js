/* attitude.js: the vehicle's attitude beside the rig, as an artificial horizon with a heading tape.
 *
 * Plain JavaScript, Canvas 2D, no library.  Aerospace convention (radians in, degrees shown):
 * roll positive right wing down, pitch positive nose up, yaw (heading) clockwise from north.
 *
 *   var ai = MotionbaseAttitude.create(canvas);
 *   ai.draw(roll, pitch, yaw);
 *
 * The aircraft symbol is fixed; the horizon moves: in a right bank it turns anticlockwise (its right end
 * rises, the ground fills the right), nose up moves it down (more sky).  The roll scale (10, 20, 30, 45,
 * 60°) is fixed on the bezel and the sky pointer turns with the horizon.
 *
 * Needs canvas_fit.js (window.MotionbaseCanvas: the backing store's size) loaded before it.
 */
(function (global) {
  "use strict";

  var DEG = 180 / Math.PI;
  var SKY = "#3a87d0";
  var SKY_TOP = "#2a6db0";
  var GROUND = "#8b5a2b";
  var GROUND_LOW = "#6b4220";
  var FONT = "-apple-system, 'Segoe UI', Roboto, Helvetica, Arial, sans-serif";
  var PITCH_RANGE = 30; // degrees of pitch from the centre to the rim
  var ROLL_TICKS = [10, 20, 30, 45, 60];
  var CARDINAL = { 0: "N", 90: "E", 180: "S", 270: "W" };

  function wrap360(d) {
    d = d % 360;
    return d < 0 ? d + 360 : d;
  }
  function signed(d, digits) {
    var s = d.toFixed(digits);
    if (+s === 0) s = (0).toFixed(digits);
    return (d > 0 && +s !== 0 ? "+" : "") + s;
  }

  function create(canvas) {
    var ctx = canvas.getContext("2d");
    var cssW = 0;
    var cssH = 0;
    var dpr = 1;
    var draws = 0;
    var last = null;
    var texts = [];
    var lastLayout = null;

    var box = global.MotionbaseCanvas.fit(canvas, function (b) {
      cssW = b.width;
      cssH = b.height;
      dpr = b.ratio;
      if (last) draw(last[0], last[1], last[2]);
    });

    /** Layout: the horizon disc on top, the heading tape under it, the readouts (1 to 3 rows) at the bottom. */
    function layout(readouts) {
      ctx.font = "12px " + FONT;
      // Rows are chosen for the widest readouts, so the disc keeps its size as the numbers change.
      var widths = ["roll -180.0°", "pitch -90.0°", "heading 000°"].map(function (t) {
        return ctx.measureText(t).width + 14;
      });
      var rows = widths[0] + widths[1] + widths[2] <= cssW ? [readouts] : widths[0] + widths[1] <= cssW
        ? [readouts.slice(0, 2), readouts.slice(2)] : readouts.map(function (t) { return [t]; }); // prettier-ignore
      var tapeH = 30;
      var textH = 17 * rows.length;
      var size = Math.max(20, Math.min(cssW - 8, cssH - tapeH - textH - 14));
      var R = size / 2;
      var cy = 4 + R;
      return { R: R, cx: cssW / 2, cy: cy, tapeY: cy + R + 6, tapeH: tapeH, textY: cy + R + 6 + tapeH + 4, rows: rows };
    }

    function label(text, x, y, opts) {
      opts = opts || {};
      ctx.font = (opts.bold ? "bold " : "") + (opts.size || 12) + "px " + FONT;
      ctx.textAlign = opts.align || "center";
      ctx.textBaseline = "middle";
      if (opts.halo) {
        ctx.lineWidth = 3;
        ctx.strokeStyle = opts.halo;
        ctx.strokeText(text, x, y);
      }
      ctx.fillStyle = opts.color || "#1c2128";
      ctx.fillText(text, x, y);
      texts.push({ text: text, x: x, y: y });
    }

    function horizon(L, rollDeg, pitchDeg) {
      var R = L.R;
      var ppd = R / PITCH_RANGE; // pixels per degree of pitch
      ctx.save();
      ctx.beginPath();
      ctx.arc(L.cx, L.cy, R, 0, 2 * Math.PI);
      ctx.clip();
      ctx.translate(L.cx, L.cy);
      // Canvas y points down, so a positive ctx.rotate turns clockwise: the horizon turns by −roll.
      ctx.rotate(-rollDeg / DEG);
      var h = pitchDeg * ppd; // nose up: the horizon moves down
      var big = 3 * R;
      var sky = ctx.createLinearGradient(0, h - R * 1.5, 0, h);
      sky.addColorStop(0, SKY_TOP);
      sky.addColorStop(1, SKY);
      ctx.fillStyle = sky;
      ctx.fillRect(-big, h - big * 2, 2 * big, big * 2);
      var ground = ctx.createLinearGradient(0, h, 0, h + R * 1.5);
      ground.addColorStop(0, GROUND);
      ground.addColorStop(1, GROUND_LOW);
      ctx.fillStyle = ground;
      ctx.fillRect(-big, h, 2 * big, big * 2);
      ctx.strokeStyle = "#ffffff";
      ctx.lineWidth = 2;
      ctx.beginPath();
      ctx.moveTo(-big, h);
      ctx.lineTo(big, h);
      ctx.stroke();
      // Pitch ladder every 10° (short marks at the 5s), numbered at both ends.
      ctx.lineWidth = 1.5;
      var lo = Math.ceil((pitchDeg - PITCH_RANGE * 1.2) / 5) * 5;
      var hi = Math.floor((pitchDeg + PITCH_RANGE * 1.2) / 5) * 5;
      for (var p = lo; p <= hi; p += 5) {
        if (p === 0 || Math.abs(p) > 90) continue;
        var y = h - p * ppd;
        var w = p % 10 === 0 ? R * 0.28 : R * 0.12;
        ctx.beginPath();
        ctx.moveTo(-w, y);
        ctx.lineTo(w, y);
        ctx.stroke();
        if (p % 10 === 0) {
          label(String(Math.abs(p)), -w - 10, y, { size: 10, color: "#ffffff" });
          label(String(Math.abs(p)), w + 10, y, { size: 10, color: "#ffffff" });
        }
      }
      // Sky pointer: turns with the horizon, points at the bank on the fixed scale.
      ctx.fillStyle = "#ffffff";
      ctx.beginPath();
      ctx.moveTo(0, -R + 12);
      ctx.lineTo(-6, -R + 22);
      ctx.lineTo(6, -R + 22);
      ctx.closePath();
      ctx.fill();
      ctx.restore();

      // Fixed roll scale on the bezel.
      ctx.save();
      ctx.translate(L.cx, L.cy);
      ctx.strokeStyle = "#ffffff";
      ctx.lineWidth = 1.5;
      ctx.beginPath();
      ctx.arc(0, 0, R - 6, (-90 - 60) / DEG, (-90 + 60) / DEG);
      ctx.stroke();
      [0].concat(ROLL_TICKS, ROLL_TICKS.map(function (t) {
        return -t;
      })).forEach(function (t) {
        var a = (t - 90) / DEG;
        var len = t === 0 ? 10 : Math.abs(t) % 30 === 0 ? 9 : 5;
        ctx.lineWidth = Math.abs(t) % 30 === 0 ? 2 : 1.5;
        ctx.beginPath();
        ctx.moveTo(Math.cos(a) * (R - 6), Math.sin(a) * (R - 6));
        ctx.lineTo(Math.cos(a) * (R - 6 - len), Math.sin(a) * (R - 6 - len));
        ctx.stroke();
      });
      ctx.restore();

      // Fixed aircraft symbol: two wings and a centre dot.
      ctx.save();
      ctx.translate(L.cx, L.cy);
      ctx.lineWidth = 4;
      ctx.strokeStyle = "#111111";
      var wing = R * 0.42;
      var gap = R * 0.12;
      ctx.beginPath();
      ctx.moveTo(-wing, 0);
      ctx.lineTo(-gap, 0);
      ctx.lineTo(-gap, 6);
      ctx.moveTo(wing, 0);
      ctx.lineTo(gap, 0);
      ctx.lineTo(gap, 6);
      ctx.stroke();
      ctx.lineWidth = 2;
      ctx.strokeStyle = "#ffd400";
      ctx.stroke();
      ctx.beginPath();
      ctx.arc(0, 0, 3, 0, 2 * Math.PI);
      ctx.fillStyle = "#ffd400";
      ctx.fill();
      ctx.restore();

      ctx.beginPath();
      ctx.arc(L.cx, L.cy, R, 0, 2 * Math.PI);
      ctx.strokeStyle = "#2b2f36";
      ctx.lineWidth = 2;
      ctx.stroke();
    }

    function headingTape(L, hdg) {
      var x0 = 4;
      var w = cssW - 8;
      var y0 = L.tapeY;
      var h = L.tapeH;
      var span = 60; // degrees across the tape
      var ppd = w / span;
      ctx.save();
      ctx.fillStyle = "#1f242b";
      ctx.fillRect(x0, y0, w, h);
      ctx.beginPath();
      ctx.rect(x0, y0, w, h);
      ctx.clip();
      ctx.strokeStyle = "#ffffff";
      ctx.lineWidth = 1;
      var first = Math.floor((hdg - span / 2) / 5) * 5;
      for (var d = first; d <= hdg + span / 2 + 5; d += 5) {
        var x = L.cx + (d - hdg) * ppd;
        var major = d % 10 === 0;
        ctx.beginPath();
        ctx.moveTo(x, y0);
        ctx.lineTo(x, y0 + (major ? 8 : 4));
        ctx.stroke();
        var k = wrap360(d);
        if (major && Math.abs(x - L.cx) > 34) label(CARDINAL[k] || String(k), x, y0 + 19, { size: 10, color: "#d8dee6" });
      }
      ctx.restore();
      // The lubber line and the heading in degrees, boxed in the middle.
      var txt = String(Math.round(wrap360(hdg)) % 360).padStart(3, "0") + "°";
      ctx.fillStyle = "#000000";
      ctx.fillRect(L.cx - 24, y0 + 9, 48, h - 10);
      ctx.strokeStyle = "#ffd400";
      ctx.lineWidth = 1.5;
      ctx.strokeRect(L.cx - 24, y0 + 9, 48, h - 10);
      ctx.beginPath();
      ctx.moveTo(L.cx, y0 + 9);
      ctx.lineTo(L.cx, y0);
      ctx.stroke();
      label(txt, L.cx, y0 + 9 + (h - 10) / 2, { size: 12, bold: true, color: "#ffffff" });
    }

    function draw(roll, pitch, yaw) {
      roll = +roll || 0;
      pitch = +pitch || 0;
      yaw = +yaw || 0;
      last = [roll, pitch, yaw];
      if (!cssW) box.resize();
      texts = [];
      ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
      ctx.clearRect(0, 0, cssW, cssH);
      var r = roll * DEG;
      var p = pitch * DEG;
      var hdg = wrap360(yaw * DEG);
      var readouts = [
        "roll " + signed(r, 1) + "°",
        "pitch " + signed(p, 1) + "°",
        "heading " + String(Math.round(hdg) % 360).padStart(3, "0") + "°",
      ];
      var L = (lastLayout = layout(readouts));
      horizon(L, r, p);
      headingTape(L, hdg);
      L.rows.forEach(function (row, i) {
        row.forEach(function (t, j) {
          label(t, (cssW * (j + 0.5)) / row.length, L.textY + 8 + 17 * i, { size: 12 });
        });
      });
      draws += 1;
    }

    box.resize();
    var ai = {
      draw: draw,
      resize: box.resize,
      drawnLabels: function () {
        return texts.slice();
      },
      /** Canvas px of the horizon disc's centre and radius (for tests and overlays). */
      geometry: function () {
        var L = lastLayout || layout(["roll", "pitch", "heading"]);
        return { cx: L.cx, cy: L.cy, r: L.R };
      },
    };
    Object.defineProperty(ai, "draws", {
      get: function () {
        return draws;
      },
    });
    return ai;
  }

  global.MotionbaseAttitude = { create: create, version: 1 };
})(typeof window !== "undefined" ? window : this);
