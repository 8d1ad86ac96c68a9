/* scene3d.js: the rig renderer shared by the HTML report and the live dashboard.
 *
 * Plain JavaScript, no library and no module system, Canvas 2D only, so it works where WebGL does not
 * (virtual machines, remote desktops, headless browsers).  It draws a SCENE (motionbase/report/scene.py):
 * bodies made of lines, convex fills, markers and labels, moved by one rigid pose per moving body and
 * frame; links (actuators) from a point on one body to a point on another, coloured by stroke use, with
 * marks at the two stroke ends.  Coordinates are the base frame {B}: x forward, y right, z down (m).
 *
 *   var view = MotionbaseScene.create(canvas, scene, {camera: "iso"});
 *   view.show(k); view.showState({poses, use, value}); view.setCamera("top"); view.setMagnify(5);
 *
 * Drawing is painter's order (far to near by mean depth per primitive); every text is drawn last with a
 * white halo so that no leg or plate ever hides a label.  This file holds the view: the cameras, the poses
 * drawn (motion magnification), the projection and near-plane clipping, the depth-sorted drawing, the
 * interaction (orbit, zoom, hover) and the public API.
 *
 * Needs loaded before it, in this order: canvas_fit.js (window.MotionbaseCanvas: the backing store's size),
 * scene_geometry.js (window.MotionbaseSceneGeometry: vectors, rotations, the SCENE compiled, the floor grids),
 * scene_overlay.js (window.MotionbaseSceneOverlay: stroke-use colours, labels, axis triad, captions, tooltip).
 * motionbase.report.assets.scene_scripts() names them in that order.
 */
(function (global) {
  "use strict";

  var G = global.MotionbaseSceneGeometry, O = global.MotionbaseSceneOverlay;
  var sub = G.sub, dot = G.dot, cross = G.cross, norm = G.norm, unit = G.unit, rotate = G.rotate;
  var transform = G.transform, matMul = G.matMul, matTMul = G.matTMul, rotLog = G.rotLog, rotExp = G.rotExp;
  var flatten = G.flatten, useColour = O.useColour;
  var ORBIT_FOV = (30 * Math.PI) / 180; // narrow lens: little perspective distortion of the rig
  var PILOT_FOV = (84 * Math.PI) / 180; // a wide lens from the pilot's eye, as in a cockpit
  var PILOT_LOOK_DOWN = (35 * Math.PI) / 180;
  var FILL_FRACTION = 0.85; // the scene bounds fill this share of the canvas
  var VERTICAL = [0, 0, -1]; // world "up" in {B} (z down): the turntable axis when orbiting

  // ------------------------------------------------------------------ the view

  function create(canvas, scene, opts) {
    opts = opts || {};
    var S = G.compile(scene), ctx = canvas.getContext("2d"), cssW = 0, cssH = 0, dpr = 1, draws = 0;
    var overlay = O.create(ctx);
    var legHits = []; // [ax, ay, bx, by, half width, link index] of the last draw, canvas px
    var markerHits = []; // [x, y, r, name]
    var magnify = 1, lastMs = 0;
    var current = null; // what the last draw showed: {k} or a live state
    var effPose = new Float64Array(Math.max(1, S.M) * 12), ghostPose = S.ghost ? new Float64Array(S.M * 12) : null;
    var liveNeutral = null;

    // The floor grids under everything (the pilot's view has a wider one), and what the cameras fit in view.
    var grids = G.floorGrids(S), span = grids.span, fitCloud = G.fitPoints(S);

    // ---- camera state
    var cam = null; // {name, mode: "orbit"|"pilot", dir, up, dist (null: fitted), zoom}
    var preset = "iso";

    function presetCamera(name) {
      var c = S.cameras[name];
      if (!c && name !== "iso") return null;
      if (!c) c = { direction: [1.3, -1.1, -0.85], up: [0, 0, -1] };
      if (c.eye) return { name: name, mode: "pilot", body: c.body || 1, eye: c.eye, forward: c.forward, up: c.up, zoom: 1 };
      return { name: name, mode: "orbit", dir: unit(c.direction), up: unit(c.up || VERTICAL), dist: null, zoom: 1 };
    }

    function setCamera(name) {
      var c = presetCamera(name);
      if (!c) throw new Error("MotionbaseScene: no camera " + JSON.stringify(name));
      preset = name;
      cam = c;
      redraw();
    }

    /** The camera basis this draw uses: eye, forward f, right r, up u (world), focal length (px). */
    function viewBasis() {
      var fov = cam.mode === "pilot" ? PILOT_FOV : ORBIT_FOV, focal = Math.min(cssW, cssH) / 2 / Math.tan(fov / 2);
      var f, up, eye;
      if (cam.mode === "pilot") {
        var b = S.bodies[cam.body], o = b && b.slot >= 0 ? b.slot * 12 : -1, e = cam.eye;
        var R = o >= 0 ? effPose.subarray(o, o + 9) : [1, 0, 0, 0, 1, 0, 0, 0, 1];
        var p = o >= 0 ? effPose.subarray(o + 9, o + 12) : [0, 0, 0];
        var apply = function (v, withP) {
          return [
            R[0] * v[0] + R[1] * v[1] + R[2] * v[2] + (withP ? p[0] : 0),
            R[3] * v[0] + R[4] * v[1] + R[5] * v[2] + (withP ? p[1] : 0),
            R[6] * v[0] + R[7] * v[1] + R[8] * v[2] + (withP ? p[2] : 0),
          ];
        };
        eye = apply(e, true);
        f = unit(apply(cam.forward || [1, 0, 0], false));
        up = unit(apply(cam.up || VERTICAL, false));
        focal *= cam.zoom;
        var r0 = unit(cross(f, up));
        // Look PILOT_LOOK_DOWN below the horizon: the platform and the base ahead are in view, as is the floor.
        f = rotate(f, r0, -PILOT_LOOK_DOWN);
        return { eye: eye, f: f, r: r0, u: cross(r0, f), focal: focal, near: 0.03 };
      }
      f = [-cam.dir[0], -cam.dir[1], -cam.dir[2]];
      var r = unit(cross(f, cam.up));
      if (norm(r) < 0.5) r = unit(cross(f, Math.abs(f[0]) < 0.9 ? [1, 0, 0] : [0, 1, 0]));
      var u = cross(r, f), dist = (cam.dist || fitDistance(f, r, u, focal)) / cam.zoom, t = S.target;
      eye = [t[0] - f[0] * dist, t[1] - f[1] * dist, t[2] - f[2] * dist];
      return { eye: eye, f: f, r: r, u: u, focal: focal, near: 0.01 * dist, dist: dist };
    }

    /** Distance at which the bounds' corners fill FILL_FRACTION of the canvas (perspective, closed form). */
    function fitDistance(f, r, u, focal) {
      var d = 0, zmax = 0, hw = (FILL_FRACTION * cssW) / 2, hh = (FILL_FRACTION * cssH) / 2;
      for (var i = 0; i < fitCloud.length; i++) {
        var rel = sub(fitCloud[i], S.target), z = dot(rel, f);
        d = Math.max(d, (focal * Math.abs(dot(rel, r))) / hw - z, (focal * Math.abs(dot(rel, u))) / hh - z);
        zmax = Math.max(zmax, -z);
      }
      return Math.max(d, zmax * 1.2 + 0.1 * span, 0.1);
    }

    // ---- sizing: canvas_fit.js keeps the backing store at the CSS size times the pixel ratio
    var box = null; // MotionbaseCanvas.fit's, once the view can draw (below)
    function onSize(b) {
      cssW = b.width;
      cssH = b.height;
      dpr = b.ratio;
      redraw();
    }

    // ---- poses
    function neutralOf(m, src, off) {
      if (S.neutralPose && S.neutralPose.length >= (m + 1) * 12) return S.neutralPose.subarray(m * 12, m * 12 + 12);
      // No neutral pose given: identity attitude, at the position that puts the body's outline on the
      // scene's neutral ghost (Stewart), else at the first frame's (or first live state's) position.
      if (!liveNeutral) {
        liveNeutral = new Float64Array(S.M * 12);
        var base = S.poses && S.poses.length >= S.M * 12 ? S.poses : src;
        var o = S.poses && S.poses.length >= S.M * 12 ? 0 : off;
        for (var j = 0; j < S.M; j++) {
          var g = ghostOffset(j);
          liveNeutral.set([1, 0, 0, 0, 1, 0, 0, 0, 1], j * 12);
          for (var a = 0; a < 3; a++) liveNeutral[j * 12 + 9 + a] = g ? g[a] : base[o + j * 12 + 9 + a];
        }
      }
      return liveNeutral.subarray(m * 12, m * 12 + 12);
    }

    /** Offset from a moving body's own outline to the neutral ghost, when the ghost is that outline moved. */
    function ghostOffset(slotIndex) {
      var body = S.bodies.filter((b) => b.slot === slotIndex)[0];
      var own = body && (body.fills[0] || body.lines[0]), ghost = S.neutral[0];
      if (slotIndex !== 0 || !own || !ghost || own.pts.length !== ghost.pts.length) return null;
      var d = [0, 0, 0], n = own.pts.length / 3;
      for (var i = 0; i < own.pts.length; i++) d[i % 3] += (ghost.pts[i] - own.pts[i]) / n;
      return d;
    }

    /** The poses drawn: the given ones, or their motion magnified about neutral. */
    function effectivePoses(src, off, out) {
      for (var m = 0; m < S.M; m++) {
        var o = off + m * 12;
        if (magnify === 1) {
          for (var i = 0; i < 12; i++) out[m * 12 + i] = src[o + i];
          continue;
        }
        var n = neutralOf(m, src, off), R = Array.prototype.slice.call(src, o, o + 9);
        var R0 = Array.prototype.slice.call(n, 0, 9), w = rotLog(matTMul(R0, R));
        var Rm = matMul(R0, rotExp([w[0] * magnify, w[1] * magnify, w[2] * magnify]));
        for (var k = 0; k < 9; k++) out[m * 12 + k] = Rm[k];
        for (var a = 0; a < 3; a++) out[m * 12 + 9 + a] = n[9 + a] + magnify * (src[o + 9 + a] - n[9 + a]);
      }
    }

    // ---- projection
    var V = null; // view basis of the current draw
    /** World point (x, y, z) → camera coordinates into out[o..o+2]: right, up, depth. */
    function toCam(x, y, z, out, o) {
      var dx = x - V.eye[0], dy = y - V.eye[1], dz = z - V.eye[2];
      out[o] = dx * V.r[0] + dy * V.r[1] + dz * V.r[2];
      out[o + 1] = dx * V.u[0] + dy * V.u[1] + dz * V.u[2];
      out[o + 2] = dx * V.f[0] + dy * V.f[1] + dz * V.f[2];
    }
    /** Body-local points → camera coordinates (Float64Array 3n), through the body's drawn pose. */
    function bodyToCam(pts, poses, body) {
      var n = pts.length / 3, out = new Float64Array(pts.length), b = S.bodies[body];
      var o = b && b.slot >= 0 ? b.slot * 12 : -1;
      for (var i = 0; i < n; i++) {
        if (o < 0) toCam(pts[3 * i], pts[3 * i + 1], pts[3 * i + 2], out, 3 * i);
        else {
          var w = transform(poses, o, pts, 3 * i);
          toCam(w[0], w[1], w[2], out, 3 * i);
        }
      }
      return out;
    }
    function sx(c, o) { return cssW / 2 + (V.focal * c[o]) / c[o + 2]; }
    function sy(c, o) { return cssH / 2 - (V.focal * c[o + 1]) / c[o + 2]; }
    function meanDepth(c) {
      var s = 0, n = c.length / 3;
      for (var i = 0; i < n; i++) s += c[3 * i + 2];
      return s / Math.max(1, n);
    }
    function allInFront(c) {
      for (var i = 2; i < c.length; i += 3) if (c[i] < V.near) return false;
      return true;
    }
    /** Screen segments of a camera-space polyline, clipped at the near plane: [[x0,y0,x1,y1,...], ...]. */
    function polyline(c, closed) {
      var n = c.length / 3, flat = [];
      var i;
      if (allInFront(c)) {
        for (i = 0; i < n; i++) flat.push(sx(c, 3 * i), sy(c, 3 * i));
        if (closed && n > 2) flat.push(flat[0], flat[1]);
        return [flat];
      }
      var paths = [], segs = closed ? n : n - 1;
      for (i = 0; i < segs; i++) {
        var s = clipSegment(c, 3 * i, 3 * ((i + 1) % n));
        if (s) paths.push(s);
      }
      return paths;
    }
    function clipSegment(c, a, b) {
      var za = c[a + 2], zb = c[b + 2];
      if (za < V.near && zb < V.near) return null;
      var p = [c[a], c[a + 1], za], q = [c[b], c[b + 1], zb];
      if (za < V.near || zb < V.near) {
        var t = (V.near - za) / (zb - za), m = [p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1]), V.near];
        if (za < V.near) p = m;
        else q = m;
      }
      return [sx(p, 0), sy(p, 0), sx(q, 0), sy(q, 0)];
    }
    /** Screen polygon of a camera-space convex polygon clipped at the near plane (Sutherland-Hodgman). */
    function polygon(c) {
      var n = c.length / 3, out = [];
      var i;
      if (allInFront(c)) {
        for (i = 0; i < n; i++) out.push(sx(c, 3 * i), sy(c, 3 * i));
        return out;
      }
      for (i = 0; i < n; i++) {
        var a = 3 * i, b = 3 * ((i + 1) % n), ina = c[a + 2] >= V.near, inb = c[b + 2] >= V.near;
        if (ina) out.push(sx(c, a), sy(c, a));
        if (ina !== inb) {
          var t = (V.near - c[a + 2]) / (c[b + 2] - c[a + 2]);
          var m = [c[a] + t * (c[b] - c[a]), c[a + 1] + t * (c[b + 1] - c[a + 1]), V.near];
          out.push(sx(m, 0), sy(m, 0));
        }
      }
      return out.length >= 6 ? out : null;
    }

    // ---- drawing
    function frameArrays() {
      if (!current) return null;
      if (current.k != null) {
        var k = current.k;
        return {
          poses: S.poses,
          off: k * S.M * 12,
          use: S.use,
          uoff: k * S.L,
          value: S.value,
          ghost: S.ghost,
        };
      }
      return { poses: current.poses, off: 0, use: current.use, uoff: 0, value: current.value, ghost: current.ghost };
    }

    function render() {
      // Page zoom or a move to another screen changes the pixel ratio without resizing the element.
      if ((global.devicePixelRatio || 1) !== dpr) return box.resize();
      var t0 = global.performance ? performance.now() : Date.now(), A = frameArrays();
      if (A && A.poses && S.M) effectivePoses(A.poses, A.off, effPose);
      if (A && A.ghost && ghostPose) effectivePoses(A.ghost, A.off, ghostPose);
      V = viewBasis();
      var prims = [];
      overlay.begin(cssW, cssH);
      legHits = [];
      markerHits = [];
      var pending = []; // texts, drawn after every primitive

      ctx.setTransform(dpr, 0, 0, dpr, 0, 0); ctx.clearRect(0, 0, cssW, cssH); ctx.fillStyle = "#ffffff";
      ctx.fillRect(0, 0, cssW, cssH); ctx.lineCap = "round"; ctx.lineJoin = "round";

      if (cam.mode === "pilot") drawSky();
      drawGrid();

      // Neutral ghost (body-0 coordinates) and the moving bodies' reference poses, dashed grey.
      S.neutral.forEach(function (l) {
        var c = bodyToCam(l.pts, effPose, 0);
        prims.push({ k: "line", d: meanDepth(c), paths: polyline(c, l.closed), color: l.color, width: l.width, dash: l.dash });
      });
      if (A && A.ghost && ghostPose) {
        S.bodies.forEach(function (b, bi) {
          if (b.slot < 0) return;
          b.lines.forEach(function (l) {
            var c = bodyToCam(l.pts, ghostPose, bi);
            prims.push({ k: "line", d: meanDepth(c), paths: polyline(c, l.closed), color: "#9aa3ad", width: 1.5, dash: true });
          });
        });
      }

      S.bodies.forEach(function (b, bi) {
        b.fills.forEach(function (f) {
          var c = bodyToCam(f.pts, effPose, bi), poly = polygon(c);
          if (poly) prims.push({ k: "fill", d: meanDepth(c), poly: poly, color: f.color });
        });
        b.lines.forEach(function (l) {
          var c = bodyToCam(l.pts, effPose, bi);
          // A line lying on a plate is drawn just after it (not behind it), so plates do not veil their own edges.
          prims.push({ k: "line", d: meanDepth(c) - 1e-6, paths: polyline(c, l.closed), color: l.color, width: l.width, dash: l.dash });
        });
        b.markers.forEach(function (m) {
          var c = bodyToCam(m.pt, effPose, bi);
          if (c[2] < V.near) return;
          prims.push({ k: "marker", d: c[2] - 2e-6, x: sx(c, 0), y: sy(c, 0), r: m.size / 2 + 0.5, color: m.color, name: m.name });
        });
        b.labels.forEach(function (l) {
          var c = bodyToCam(l.pt, effPose, bi);
          if (c[2] >= V.near) pending.push({ text: l.text, x: sx(c, 0), y: sy(c, 0), size: 13, bold: true });
        });
      });

      var tc = new Float64Array(3);
      toCam(S.target[0], S.target[1], S.target[2], tc, 0);
      var centre = tc[2] > V.near ? [sx(tc, 0), sy(tc, 0)] : [cssW / 2, cssH / 2];
      S.links.forEach(function (l, i) {
        var a = worldPoint(l.from, l.fromBody), b = worldPoint(l.to, l.toBody), u = unit(sub(b, a));
        var use = A && A.use ? A.use[A.uoff + i] : NaN, c = new Float64Array(12);
        toCam(a[0], a[1], a[2], c, 0);
        toCam(b[0], b[1], b[2], c, 3);
        var marks = [];
        if (l.stroke) {
          for (var s = 0; s < 2; s++) {
            var e = l.stroke[s];
            toCam(a[0] + u[0] * e, a[1] + u[1] * e, a[2] + u[2] * e, c, 6 + 3 * s);
          }
        }
        var leg = clipSegment(c, 0, 3);
        if (!leg) return;
        if (l.stroke) {
          var lo = clipSegment(c, 0, 6), hi = clipSegment(c, 0, 9);
          if (lo) marks.push(lo[2], lo[3]);
          if (hi) marks.push(hi[2], hi[3]);
        }
        prims.push({ k: "link", d: (c[2] + c[5]) / 2, leg: leg, marks: marks, width: l.width, color: useColour(use) });
        legHits.push([leg[0], leg[1], leg[2], leg[3], l.width / 2 + 3, i]);
        if (l.label && c[2] >= V.near) {
          // The number sits just outside the leg's "from" end, away from the scene centre on screen.
          var dx = leg[0] - centre[0], dy = leg[1] - centre[1], dn = Math.sqrt(dx * dx + dy * dy) || 1;
          pending.push({ text: l.label, x: leg[0] + (14 * dx) / dn, y: leg[1] + (14 * dy) / dn, size: 13, bold: true });
        }
      });

      prims.sort(function (p, q) {
        return q.d - p.d;
      });
      for (var pi = 0; pi < prims.length; pi++) drawPrim(prims[pi]);
      // The axis triad and the captions first: the scene's labels step aside from them.
      overlay.drawTriad(V);
      overlay.drawCaptions(grids.caption, magnify, S.links.length > 0);
      for (var li = 0; li < pending.length; li++) overlay.place(pending[li], true);
      overlay.drawTexts();
      draws += 1;
      // A tooltip open during playback follows the leg's changing length and use.
      if (hoverAt && overlay.tipShown() && !drag) hover(hoverAt);
      lastMs = (global.performance ? performance.now() : Date.now()) - t0;
    }

    function worldPoint(pt, body) {
      var b = S.bodies[body], o = b && b.slot >= 0 ? b.slot * 12 : -1;
      return o < 0 ? [pt[0], pt[1], pt[2]] : transform(effPose, o, pt, 0);
    }

    /** Pilot's view: the sky above the true horizon (directions level in {B}), so roll and pitch show. */
    function drawSky() {
      var hf = sub(V.f, [VERTICAL[0] * dot(V.f, VERTICAL), VERTICAL[1] * dot(V.f, VERTICAL), VERTICAL[2] * dot(V.f, VERTICAL)]);
      if (norm(hf) < 1e-3) return; // looking straight up or down: no horizon in view
      hf = unit(hf);
      var hr = cross(hf, VERTICAL), pts = [];
      for (var s = -1; s <= 1; s += 2) {
        var d = [hf[0] + s * hr[0], hf[1] + s * hr[1], hf[2] + s * hr[2]]; // ±45° either side of ahead
        var z = dot(d, V.f);
        if (z <= 1e-6) return;
        pts.push(cssW / 2 + (V.focal * dot(d, V.r)) / z, cssH / 2 - (V.focal * dot(d, V.u)) / z);
      }
      var dx = pts[2] - pts[0], dy = pts[3] - pts[1], dn = Math.sqrt(dx * dx + dy * dy) || 1;
      dx /= dn;
      dy /= dn;
      var nx = -dy, ny = dx, ux = dot(VERTICAL, V.r), uy = -dot(VERTICAL, V.u);
      if (nx * ux + ny * uy < 0) {
        nx = -nx;
        ny = -ny;
      }
      var big = 4 * (cssW + cssH);
      // Sky on the up side of the horizon, a pale ground on the other.
      [[1, "#e8f1fa"], [-1, "#f5f3ef"]].forEach(function (side) {
        var sx_ = nx * big * side[0], sy_ = ny * big * side[0];
        ctx.beginPath(); ctx.moveTo(pts[0] - dx * big, pts[1] - dy * big);
        ctx.lineTo(pts[0] + dx * big, pts[1] + dy * big);
        ctx.lineTo(pts[0] + dx * big + sx_, pts[1] + dy * big + sy_);
        ctx.lineTo(pts[0] - dx * big + sx_, pts[1] - dy * big + sy_); ctx.closePath();
        ctx.fillStyle = side[1]; ctx.fill();
      });
      ctx.beginPath(); ctx.moveTo(pts[0] - dx * big, pts[1] - dy * big);
      ctx.lineTo(pts[0] + dx * big, pts[1] + dy * big); ctx.strokeStyle = "#b7c6d6"; ctx.lineWidth = 1; ctx.stroke();
    }

    function drawGrid() {
      var c = new Float64Array(6), grid = cam.mode === "pilot" ? grids.big : grids.floor;
      ctx.beginPath();
      for (var i = 0; i < grid.length; i++) {
        var g = grid[i];
        toCam(g[0], g[1], g[2], c, 0);
        toCam(g[3], g[4], g[5], c, 3);
        var s = clipSegment(c, 0, 3);
        if (!s) continue;
        ctx.moveTo(s[0], s[1]); ctx.lineTo(s[2], s[3]);
      }
      ctx.strokeStyle = "#e1e5ea"; ctx.lineWidth = 1; ctx.setLineDash([]); ctx.stroke();
    }

    function drawPrim(p) {
      var i;
      if (p.k === "fill") {
        ctx.beginPath(); ctx.moveTo(p.poly[0], p.poly[1]);
        for (i = 2; i < p.poly.length; i += 2) ctx.lineTo(p.poly[i], p.poly[i + 1]);
        ctx.closePath(); ctx.fillStyle = p.color; ctx.fill();
      } else if (p.k === "line") {
        ctx.beginPath();
        for (var j = 0; j < p.paths.length; j++) {
          var path = p.paths[j];
          ctx.moveTo(path[0], path[1]);
          for (i = 2; i < path.length; i += 2) ctx.lineTo(path[i], path[i + 1]);
        }
        ctx.strokeStyle = p.color; ctx.lineWidth = p.width; ctx.setLineDash(p.dash ? [5, 4] : []); ctx.stroke();
        ctx.setLineDash([]);
      } else if (p.k === "marker") {
        ctx.beginPath(); ctx.arc(p.x, p.y, p.r, 0, 2 * Math.PI); ctx.fillStyle = p.color; ctx.fill();
        markerHits.push([p.x, p.y, p.r + 3, p.name]);
      } else if (p.k === "link") {
        var L = p.leg;
        // The full travel (joint to the far stroke end) as a thin grey housing line, then the leg itself.
        if (p.marks.length === 4) {
          ctx.beginPath(); ctx.moveTo(L[0], L[1]); ctx.lineTo(p.marks[2], p.marks[3]);
          ctx.strokeStyle = "rgba(90,100,112,0.55)"; ctx.lineWidth = 2; ctx.stroke();
        }
        ctx.beginPath(); ctx.moveTo(L[0], L[1]); ctx.lineTo(L[2], L[3]); ctx.strokeStyle = "rgba(40,40,40,0.35)";
        ctx.lineWidth = p.width + 2; ctx.stroke(); ctx.strokeStyle = p.color; ctx.lineWidth = p.width;
        ctx.stroke();
        // Stroke-end marks: short crossbars at the minimum and maximum length, across the leg on screen.
        var dx = L[2] - L[0], dy = L[3] - L[1], dn = Math.sqrt(dx * dx + dy * dy) || 1, nx = -dy / dn, ny = dx / dn;
        var h = p.width * 0.5 + 5;
        ctx.beginPath();
        for (i = 0; i < p.marks.length; i += 2) {
          ctx.moveTo(p.marks[i] - nx * h, p.marks[i + 1] - ny * h);
          ctx.lineTo(p.marks[i] + nx * h, p.marks[i + 1] + ny * h);
        }
        ctx.strokeStyle = "#2b2f36"; ctx.lineWidth = 2; ctx.stroke();
      }
    }

    // ---- public drawing entry points
    function redraw() {
      if (!cssW) return;
      render();
    }
    function show(k) {
      if (!S.F) throw new Error("MotionbaseScene: this scene has no frames");
      k = Math.max(0, Math.min(S.F - 1, Math.round(+k || 0)));
      current = { k: k };
      render();
    }
    function asFloats(a) {
      if (a == null) return null;
      return ArrayBuffer.isView(a) ? a : Float64Array.from(flatten(a));
    }
    function showState(state) {
      current = {
        poses: asFloats(state.poses),
        use: asFloats(state.use),
        value: asFloats(state.value),
        ghost: asFloats(state.ghost),
      };
      render();
    }
    function setMagnify(m) {
      m = +m;
      if (!(m > 0)) throw new Error("MotionbaseScene: magnification must be > 0");
      magnify = m;
      redraw();
    }

    // ---- interaction: drag orbits, wheel zooms, double-click resets, hover explains a leg
    var drag = null;
    var hoverAt = null; // the last mouse position over the canvas (client px), while a tooltip shows
    function freeCamera() {
      if (cam.mode === "orbit" && cam.name === "free") return;
      var B = V || viewBasis();
      var dist = cam.mode === "orbit" ? B.dist : Math.max(norm(sub(B.eye, S.target)), 0.5 * span);
      var dir = cam.mode === "orbit" ? cam.dir : unit(sub(B.eye, S.target));
      if (norm(dir) < 0.5) dir = [-B.f[0], -B.f[1], -B.f[2]];
      var f = [-dir[0], -dir[1], -dir[2]], r = unit(cross(f, cam.mode === "orbit" ? cam.up : B.u));
      if (norm(r) < 0.5) r = B.r;
      cam = { name: "free", mode: "orbit", dir: dir, up: cross(r, f), dist: dist, zoom: 1 };
    }
    function onDown(ev) {
      if (ev.button !== 0) return;
      canvas.style.cursor = "grabbing";
      drag = { x: ev.clientX, y: ev.clientY, moved: false };
      if (canvas.setPointerCapture && ev.pointerId != null) {
        try {
          canvas.setPointerCapture(ev.pointerId);
        } catch (e) {
          /* synthetic events have no capturable pointer */
        }
      }
    }
    function onMove(ev) {
      if (drag) {
        var dx = ev.clientX - drag.x, dy = ev.clientY - drag.y;
        if (!drag.moved && Math.abs(dx) + Math.abs(dy) < 2) return;
        drag.moved = true;
        drag.x = ev.clientX;
        drag.y = ev.clientY;
        freeCamera();
        // Turntable: yaw about the world vertical, then pitch about the camera's right axis; the side of the
        // scene nearest the viewer follows the mouse, as if grabbed.
        var yaw = -dx * 0.008, dir = rotate(cam.dir, VERTICAL, yaw), up = rotate(cam.up, VERTICAL, yaw);
        var r = unit(cross([-dir[0], -dir[1], -dir[2]], up)), pitch = -dy * 0.008, nd = rotate(dir, r, pitch);
        var nu = rotate(up, r, pitch);
        if (dot(nu, VERTICAL) > 0.02 || Math.abs(dot(nd, VERTICAL)) > 0.999) {
          dir = nd;
          up = nu;
        }
        cam.dir = unit(dir);
        cam.up = unit(up);
        hideTip();
        redraw();
        return;
      }
      hover(ev);
    }
    function onUp() {
      drag = null;
      canvas.style.cursor = "grab";
    }
    function onWheel(ev) {
      ev.preventDefault(); // zoom the view, not the page (only while over the canvas)
      var dy = ev.deltaY * (ev.deltaMode === 1 ? 16 : ev.deltaMode === 2 ? 400 : 1);
      cam.zoom = Math.max(0.1, Math.min(20, cam.zoom * Math.exp(-dy * 0.0015)));
      redraw();
    }
    function onDblClick(ev) {
      ev.preventDefault();
      cam = presetCamera(preset);
      redraw();
    }
    function hover(ev) {
      hoverAt = { clientX: ev.clientX, clientY: ev.clientY };
      var rect = canvas.getBoundingClientRect(), x = ev.clientX - rect.left, y = ev.clientY - rect.top, best = null;
      var bestD = Infinity;
      legHits.forEach(function (h) {
        var d = segDistance(x, y, h);
        if (d < h[4] && d < bestD) {
          bestD = d;
          best = h[5];
        }
      });
      var msg = null;
      if (best != null) msg = linkText(best);
      else {
        for (var i = markerHits.length - 1; i >= 0; i--) {
          var m = markerHits[i];
          if (m[3] && Math.hypot(x - m[0], y - m[1]) < m[2]) {
            msg = m[3];
            break;
          }
        }
      }
      if (msg) showTip(msg, ev.clientX, ev.clientY);
      else hideTip();
    }
    function segDistance(x, y, h) {
      var dx = h[2] - h[0], dy = h[3] - h[1], l2 = dx * dx + dy * dy || 1;
      var t = Math.max(0, Math.min(1, ((x - h[0]) * dx + (y - h[1]) * dy) / l2));
      return Math.hypot(x - h[0] - t * dx, y - h[1] - t * dy);
    }
    function linkText(i) {
      var A = frameArrays();
      var ch = S.channels[i] || {};
      var name = ch.name || S.links[i].name, parts = [];
      if (A && A.value) {
        var v = A.value[A.uoff + i];
        if (ch.unit === "rad") parts.push(((v * 180) / Math.PI).toFixed(1) + "°");
        else parts.push(v.toFixed(3) + (ch.unit ? " " + ch.unit : ""));
      }
      if (A && A.use) parts.push(Math.round(100 * A.use[A.uoff + i]) + " % of stroke");
      return name + (parts.length ? ": " + parts.join(", ") : "");
    }
    var showTip = overlay.showTip, hideTip = overlay.hideTip;

    canvas.addEventListener("pointerdown", onDown);
    canvas.addEventListener("pointermove", onMove);
    canvas.addEventListener("pointerup", onUp);
    canvas.addEventListener("pointercancel", onUp);
    canvas.addEventListener("pointerleave", function () {
      if (!drag) hideTip();
      hoverAt = null;
    });
    canvas.addEventListener("wheel", onWheel, { passive: false });
    canvas.addEventListener("dblclick", onDblClick);
    canvas.style.touchAction = "none";
    canvas.style.cursor = "grab";

    // Until a frame or a live state arrives, the moving bodies rest at neutral (not collapsed at the origin).
    for (var m0 = 0; m0 < S.M; m0++) effPose.set(neutralOf(m0, effPose, 0), m0 * 12);
    liveNeutral = null; // without frames, the first live state (not this rest pose) is the fallback neutral
    preset = opts.camera || "iso";
    cam = presetCamera(preset) || presetCamera("iso");
    box = global.MotionbaseCanvas.fit(canvas, onSize);
    box.resize();
    if (S.F && opts.frame !== null) show(opts.frame || 0);

    var view = {
      show: show,
      showState: showState,
      setCamera: setCamera,
      setMagnify: setMagnify,
      resize: box.resize,
      drawnLabels: function () {
        return overlay.labels().map(function (l) {
          return { text: l.text, x: l.x, y: l.y, width: l.width, height: l.height };
        });
      },
      redraw: redraw,
      /** Canvas px [x, y] of a world point ({B}, m) under the current camera, or null behind it. */
      project: function (p) {
        if (!V) return null;
        var c = new Float64Array(3);
        toCam(p[0], p[1], p[2], c, 0);
        return c[2] < V.near ? null : [sx(c, 0), sy(c, 0)];
      },
      /** Canvas px [x, y] of a point given in a body's own frame, through the body's drawn pose. */
      projectOnBody: function (body, p) {
        if (!V) return null;
        var w = worldPoint(p, body);
        return view.project(w);
      },
    };
    Object.defineProperties(view, {
      draws: { get: function () { return draws; } }, // prettier-ignore
      camera: { get: function () { return cam.name; } }, // prettier-ignore
      magnify: { get: function () { return magnify; } }, // prettier-ignore
      frameCount: { get: function () { return S.F; } }, // prettier-ignore
      frame: { get: function () { return current && current.k != null ? current.k : -1; } }, // prettier-ignore
      lastDrawMs: { get: function () { return lastMs; } }, // prettier-ignore
    });
    return view;
  }

  global.MotionbaseScene = { create: create, useColour: useColour, decode: G.decode, version: 1 };
})(typeof window !== "undefined" ? window : this);
