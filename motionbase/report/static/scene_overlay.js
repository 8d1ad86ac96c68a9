/* scene_overlay.js: what the rig renderer (scene3d.js) draws over the scene, in screen space.
 *
 * Needs scene_geometry.js (window.MotionbaseSceneGeometry) loaded before it; loaded before scene3d.js,
 * which uses it as window.MotionbaseSceneOverlay.  Plain JavaScript, Canvas 2D, no library.
 *
 * What it holds: the stroke-use colour scale (useColour) and its colour bar; the texts of a draw, placed
 * inside the canvas, a movable one stepping aside from those already placed, and all drawn last with a white
 * halo so that no leg or plate ever hides a label; the axis triad; the captions; the hover tooltip.
 *
 *   var overlay = MotionbaseSceneOverlay.create(ctx);
 *   overlay.begin(width, height); overlay.drawTriad(basis); overlay.place({text, x, y}, true);
 *   overlay.drawTexts(); overlay.labels(); overlay.showTip(msg, clientX, clientY);
 */
(function (global) {
  "use strict";

  var dot = global.MotionbaseSceneGeometry.dot;
  var USE_STOPS = [
    [0.0, [26, 152, 80]],
    [0.5, [254, 224, 139]],
    [0.8, [252, 141, 89]],
    [1.0, [215, 48, 39]],
  ];
  var BEYOND = [127, 0, 0];
  var FONT = "-apple-system, 'Segoe UI', Roboto, Helvetica, Arial, sans-serif";
  var AXES = [
    { text: "x forward", v: [1, 0, 0], color: "#c0392b" },
    { text: "y right", v: [0, 1, 0], color: "#1e8449" },
    { text: "z down", v: [0, 0, 1], color: "#1f5fa8" },
  ];

  /** Stroke use (fraction) → CSS colour: green at 0, yellow, orange, red at 1, dark red beyond. */
  function useColour(u) {
    if (!(u <= 1)) return u > 1 ? "rgb(" + BEYOND.join(",") + ")" : "rgb(128,128,128)"; // NaN: grey
    if (u < 0) u = 0;
    for (var i = 1; i < USE_STOPS.length; i++) {
      var a = USE_STOPS[i - 1], b = USE_STOPS[i], w = (u - a[0]) / (b[0] - a[0]);
      if (u <= b[0]) return "rgb(" + [0, 1, 2].map((c) => Math.round(a[1][c] + w * (b[1][c] - a[1][c]))).join(",") + ")";
    }
    return "rgb(" + USE_STOPS[USE_STOPS.length - 1][1].join(",") + ")";
  }

  function create(ctx) {
    var cssW = 0, cssH = 0, labels = [], tip = null;

    /** A new draw on a canvas of width × height CSS px: no text placed yet. */
    function begin(width, height) {
      cssW = width;
      cssH = height;
      labels = [];
    }

    /** Place a text (kept inside the canvas; a movable one steps aside from texts already placed). */
    function text(t, movable) {
      var size = t.size || 12;
      ctx.font = (t.bold ? "bold " : "") + size + "px " + FONT;
      var w = ctx.measureText(t.text).width;
      // A text whose anchor is well off the canvas (pilot's view) is not pulled onto it: it would mislead.
      if (t.x < -30 || t.x > cssW + 30 || t.y < -30 || t.y > cssH + 30) return;
      var align = t.align || "center", x0 = align === "left" ? t.x : align === "right" ? t.x - w : t.x - w / 2;
      var tries = movable ? [[0, 0], [0, 1], [0, -1], [1, 0], [-1, 0], [0, 2], [0, -2], [1, 1], [-1, -1]] : [[0, 0]];
      for (var i = 0; i < tries.length; i++) {
        var left = Math.max(3, Math.min(cssW - 3 - w, x0 + tries[i][0] * (w + 4)));
        var y = Math.max(size / 2 + 3, Math.min(cssH - size / 2 - 3, t.y + tries[i][1] * (size + 2)));
        var box = { text: t.text, x: left + w / 2, y: y, width: w, height: size, color: t.color, font: ctx.font };
        if (!labels.some((l) => overlap(l, box))) break;
      }
      labels.push(box);
    }
    function overlap(a, b) {
      return Math.abs(a.x - b.x) < (a.width + b.width) / 2 + 1 && Math.abs(a.y - b.y) < (a.height + b.height) / 2;
    }
    /** Every text, last, with a white halo: no leg or plate ever covers one. */
    function drawTexts() {
      ctx.textAlign = "left"; ctx.textBaseline = "middle"; ctx.lineWidth = 4;
      ctx.strokeStyle = "rgba(255,255,255,0.92)";
      labels.forEach(function (l) {
        ctx.font = l.font;
        ctx.strokeText(l.text, l.x - l.width / 2, l.y);
        ctx.fillStyle = l.color || "#1c2128";
        ctx.fillText(l.text, l.x - l.width / 2, l.y);
      });
    }

    /** The axis triad, bottom left: the world axes of {B} turned as the camera (basis V: r, u, f) sees them. */
    function drawTriad(V) {
      // No perspective: the arrows are the axes projected on the screen plane.
      // Room on every side for a name (about 60 px wide) beyond an arrow's tip.
      var ox = Math.min(92, cssW / 4), oy = cssH - Math.min(56, cssH / 4), len = 28, boxes = [];
      ctx.setLineDash([]);
      AXES.forEach(function (a) {
        var vx = dot(a.v, V.r), vy = -dot(a.v, V.u), vn = Math.sqrt(vx * vx + vy * vy);
        ctx.strokeStyle = a.color; ctx.fillStyle = a.color; ctx.lineWidth = 2.5;
        var lx, ly;
        if (vn > 0.2) {
          var ex = ox + vx * len, ey = oy + vy * len;
          ctx.beginPath(); ctx.moveTo(ox, oy); ctx.lineTo(ex, ey); ctx.stroke();
          // arrow head
          var hx = vx / vn, hy = vy / vn;
          ctx.beginPath(); ctx.moveTo(ex + hx * 5, ey + hy * 5);
          ctx.lineTo(ex - hx * 3 - hy * 4, ey - hy * 3 + hx * 4);
          ctx.lineTo(ex - hx * 3 + hy * 4, ey - hy * 3 - hx * 4); ctx.closePath(); ctx.fill();
          // The name's box starts just beyond the tip, on the arrow's line.
          ctx.font = "bold 12px " + FONT;
          var tw = ctx.measureText(a.text).width, gap = 6 + Math.abs(hx) * (tw / 2) + Math.abs(hy) * 7;
          lx = ex + hx * gap;
          ly = ey + hy * gap;
        } else {
          // Pointing at (dot) or away from (cross) the viewer.
          var toward = dot(a.v, V.f) < 0;
          ctx.beginPath(); ctx.arc(ox, oy, 5, 0, 2 * Math.PI); ctx.stroke();
          if (toward) {
            ctx.beginPath(); ctx.arc(ox, oy, 1.8, 0, 2 * Math.PI); ctx.fill();
          } else {
            ctx.beginPath(); ctx.moveTo(ox - 3.5, oy - 3.5); ctx.lineTo(ox + 3.5, oy + 3.5);
            ctx.moveTo(ox + 3.5, oy - 3.5); ctx.lineTo(ox - 3.5, oy + 3.5); ctx.stroke();
          }
          lx = ox;
          ly = oy + 16;
        }
        boxes.push({ text: a.text, x: lx, y: ly, color: a.color, size: 12, bold: true });
      });
      // Keep the three axis names apart: push a name down while it overlaps one already placed.
      ctx.font = "bold 12px " + FONT;
      for (var i = 0; i < boxes.length; i++) {
        var w = ctx.measureText(boxes[i].text).width;
        boxes[i].w = w;
        boxes[i].x = Math.max(3 + w / 2, Math.min(cssW - 3 - w / 2, boxes[i].x));
        boxes[i].y = Math.max(10, Math.min(cssH - 10, boxes[i].y));
        for (var tries = 0; tries < 6; tries++) {
          var hit = false;
          for (var j = 0; j < i; j++) {
            if (Math.abs(boxes[i].x - boxes[j].x) < (w + boxes[j].w) / 2 + 2 && Math.abs(boxes[i].y - boxes[j].y) < 14) {
              boxes[i].y = boxes[j].y + (boxes[i].y >= boxes[j].y || boxes[j].y - 15 < 10 ? 15 : -15);
              if (boxes[i].y > cssH - 10) boxes[i].y = boxes[j].y - 15;
              hit = true;
            }
          }
          if (!hit) break;
        }
        text(boxes[i]);
      }
    }

    /** Captions: the grid spacing, the magnification (when not 1), the stroke-use colour bar (when there are links). */
    function drawCaptions(gridCaption, magnify, useScale) {
      text({ text: gridCaption, x: cssW - 8, y: cssH - 12, size: 11, align: "right", color: "#5b6470" });
      if (magnify !== 1) {
        text({ text: "motion ×" + (+magnify.toFixed(2)), x: cssW - 8, y: 14, size: 13, bold: true, align: "right", color: "#a04000" });
      }
      if (useScale) {
        var bw = Math.min(120, cssW * 0.25), bx = cssW - 8 - bw, by = cssH - 34;
        var grad = ctx.createLinearGradient(bx, 0, bx + bw, 0);
        USE_STOPS.forEach(function (s) {
          grad.addColorStop(s[0], "rgb(" + s[1].join(",") + ")");
        });
        ctx.fillStyle = grad; ctx.fillRect(bx, by, bw, 7);
        text({ text: "stroke use 0 – 100 %", x: bx + bw / 2, y: by - 9, size: 11, color: "#5b6470" });
      }
    }

    // ---- the hover tooltip: one element on the page, fixed, beside the mouse
    function showTip(msg, cx, cy) {
      if (!tip) {
        tip = document.createElement("div");
        tip.className = "mb-scene-tip";
        tip.style.cssText =
          "position:fixed;pointer-events:none;z-index:20;background:rgba(28,33,40,0.9);color:#fff;" +
          "font:12px " + FONT + ";padding:3px 7px;border-radius:4px;white-space:nowrap;";
        document.body.appendChild(tip);
      }
      tip.textContent = msg;
      tip.style.left = cx + 12 + "px";
      tip.style.top = cy + 12 + "px";
      tip.style.display = "block";
    }
    function hideTip() {
      if (tip) tip.style.display = "none";
    }
    function tipShown() {
      return !!tip && tip.style.display !== "none";
    }

    return {
      begin: begin,
      place: text,
      drawTexts: drawTexts,
      drawTriad: drawTriad,
      drawCaptions: drawCaptions,
      labels: function () {
        return labels;
      },
      showTip: showTip,
      hideTip: hideTip,
      tipShown: tipShown,
    };
  }

  global.MotionbaseSceneOverlay = { create: create, useColour: useColour };
})(typeof window !== "undefined" ? window : this);
