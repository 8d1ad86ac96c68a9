/* scene_geometry.js: the maths and data of the rig renderer (scene3d.js), no drawing.
 *
 * Needs nothing loaded before it; loaded before scene_overlay.js and scene3d.js, which use it as
 * window.MotionbaseSceneGeometry.  Plain JavaScript, no library and no module system.
 *
 * What it holds: 3-vectors and row-major 3×3 rotations (Rodrigues, matrix log and exp), rigid poses
 * (12 numbers: R then p), the typed-array specs of a SCENE (motionbase/report/scene.py) decoded, a SCENE
 * compiled once into the arrays the renderer draws from, the points the orbit cameras fit in view, and the
 * floor grids.  Coordinates are the base frame {B}: x forward, y right, z down (m).
 */
(function (global) {
  "use strict";

  // ------------------------------------------------------------------ vectors, rotations, poses

  function flatten(a, out) {
    out = out || [];
    for (var i = 0; i < a.length; i++) {
      if (Array.isArray(a[i]) || ArrayBuffer.isView(a[i])) flatten(a[i], out);
      else out.push(+a[i]);
    }
    return out;
  }

  /** A typed-array spec {dtype, shape, bdata} (base64, little endian) → Float32Array/Float64Array, once. */
  function decode(spec) {
    if (spec == null) return null;
    if (ArrayBuffer.isView(spec)) return spec;
    if (Array.isArray(spec)) return Float64Array.from(flatten(spec));
    var bin = atob(spec.bdata), bytes = new Uint8Array(bin.length);
    for (var i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    var T = { f4: Float32Array, f8: Float64Array, i4: Int32Array, u1: Uint8Array }[spec.dtype] || Float32Array;
    return new T(bytes.buffer);
  }

  function sub(a, b) { return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]; }
  function dot(a, b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
  function cross(a, b) { return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]; }
  function norm(a) { return Math.sqrt(dot(a, a)); }
  function unit(a) {
    var n = norm(a);
    return n > 1e-12 ? [a[0] / n, a[1] / n, a[2] / n] : [0, 0, 0];
  }
  /** Rotate v about the unit axis k by angle t (Rodrigues). */
  function rotate(v, k, t) {
    var c = Math.cos(t), s = Math.sin(t), kv = cross(k, v), kd = dot(k, v) * (1 - c);
    return [v[0] * c + kv[0] * s + k[0] * kd, v[1] * c + kv[1] * s + k[1] * kd, v[2] * c + kv[2] * s + k[2] * kd];
  }

  /** R·q + p for the pose at pose[o..o+11] (row-major R, then p) and the point q at pts[i..i+2]. */
  function transform(pose, o, pts, i) {
    var x = pts[i], y = pts[i + 1], z = pts[i + 2];
    return [
      pose[o] * x + pose[o + 1] * y + pose[o + 2] * z + pose[o + 9],
      pose[o + 3] * x + pose[o + 4] * y + pose[o + 5] * z + pose[o + 10],
      pose[o + 6] * x + pose[o + 7] * y + pose[o + 8] * z + pose[o + 11],
    ];
  }

  // Rotations are row-major 3×3 arrays (9 numbers), as in the scene's poses.
  function matMul(a, b) {
    var o = new Array(9);
    for (var i = 0; i < 3; i++)
      for (var j = 0; j < 3; j++) o[i * 3 + j] = a[i * 3] * b[j] + a[i * 3 + 1] * b[3 + j] + a[i * 3 + 2] * b[6 + j];
    return o;
  }
  function matTMul(a, b) {
    // aᵀ·b
    var o = new Array(9);
    for (var i = 0; i < 3; i++)
      for (var j = 0; j < 3; j++) o[i * 3 + j] = a[i] * b[j] + a[3 + i] * b[3 + j] + a[6 + i] * b[6 + j];
    return o;
  }
  /** Rotation vector (axis·angle) of a rotation matrix: the matrix logarithm. */
  function rotLog(q) {
    var c = Math.max(-1, Math.min(1, (q[0] + q[4] + q[8] - 1) / 2)), th = Math.acos(c);
    var w = [q[7] - q[5], q[2] - q[6], q[3] - q[1]], s = Math.sin(th);
    if (th < 1e-7) return [w[0] / 2, w[1] / 2, w[2] / 2];
    if (s > 1e-6) {
      var f = th / (2 * s);
      return [w[0] * f, w[1] * f, w[2] * f];
    }
    // Near 180°: the axis is the dominant column of (Q + I)/2.
    var d = [q[0], q[4], q[8]], i = d[0] >= d[1] && d[0] >= d[2] ? 0 : d[1] >= d[2] ? 1 : 2;
    var col = [(q[i] + (i === 0 ? 1 : 0)) / 2, (q[3 + i] + (i === 1 ? 1 : 0)) / 2, (q[6 + i] + (i === 2 ? 1 : 0)) / 2];
    var a = unit(col);
    return [a[0] * th, a[1] * th, a[2] * th];
  }
  /** Rotation matrix of a rotation vector: the matrix exponential. */
  function rotExp(w) {
    var th = norm(w);
    if (th < 1e-12) return [1, 0, 0, 0, 1, 0, 0, 0, 1];
    var k = [w[0] / th, w[1] / th, w[2] / th], s = Math.sin(th), c1 = 1 - Math.cos(th), x = k[0], y = k[1], z = k[2];
    return [
      1 - c1 * (y * y + z * z), -s * z + c1 * x * y, s * y + c1 * x * z,
      s * z + c1 * x * y, 1 - c1 * (x * x + z * z), -s * x + c1 * y * z,
      -s * y + c1 * x * z, s * x + c1 * y * z, 1 - c1 * (x * x + y * y),
    ]; // prettier-ignore
  }

  // ------------------------------------------------------------------ the scene, compiled once

  function points(list) { return Float64Array.from(flatten(list || [])); }

  function compile(scene) {
    var slot = 0;
    var bodies = (scene.bodies || []).map(function (b, i) {
      var moving = i > 0 && !!b.moving;
      return {
        name: b.name || "body " + i,
        slot: moving ? slot++ : -1,
        lines: (b.lines || []).map((l) => ({
          pts: points(l.points),
          color: l.color || "#444",
          width: l.width || 1,
          closed: !!l.closed,
          dash: !!l.dash,
        })),
        fills: (b.fills || []).map((f) => ({ pts: points(f.points), color: f.color || "rgba(128,128,128,0.4)" })),
        markers: (b.markers || []).map((m) => ({
          pt: points(m.point),
          color: m.color || "#333",
          size: m.size || 5,
          name: m.name || "",
        })),
        labels: (b.labels || []).map((l) => ({ pt: points(l.point), text: String(l.text) })),
      };
    });
    var bodyTexts = {};
    bodies.forEach((b) => b.labels.forEach((l) => (bodyTexts[l.text] = true)));
    var links = (scene.links || []).map(function (l, i) {
      return {
        name: l.name || "link " + (i + 1),
        fromBody: l.from[0],
        from: points(l.from[1]),
        toBody: l.to[0],
        to: points(l.to[1]),
        width: l.width || 5,
        stroke: l.stroke || null,
        // The scene may already number the actuators as body labels; draw each number once.
        label: l.label != null && !bodyTexts[String(l.label)] ? String(l.label) : null,
      };
    });
    var fr = scene.frames || {};
    var poses = decode(fr.poses), M = slot, L = links.length || (scene.channels || []).length;
    var F = fr.t ? decode(fr.t).length : poses && M ? poses.length / (12 * M) : 0, use = decode(fr.use);
    if (use && F) L = use.length / F;
    var b0 = (scene.bounds && scene.bounds[0]) || [-1, -1, -1], b1 = (scene.bounds && scene.bounds[1]) || [1, 1, 1];
    return {
      kind: scene.kind,
      bodies: bodies,
      links: links,
      neutral: (scene.neutral || []).map((l) => ({
        pts: points(l.points),
        color: l.color || "#8a94a0",
        dash: l.dash !== false,
        width: l.width || 1.5,
        closed: l.closed !== false,
      })),
      bounds: [b0.slice(), b1.slice()],
      target: scene.target ? scene.target.slice() : [(b0[0] + b1[0]) / 2, (b0[1] + b1[1]) / 2, (b0[2] + b1[2]) / 2],
      cameras: scene.cameras || {},
      channels: scene.channels || [],
      M: M,
      L: L,
      F: F,
      t: decode(fr.t),
      poses: poses,
      use: use,
      value: decode(fr.value),
      ghost: decode(fr.ghost),
      neutralPose: scene.neutral_pose ? Float64Array.from(flatten(scene.neutral_pose)) : null,
    };
  }

  /** Points the orbit cameras fit in view: the ground body, and the moving bodies at a dozen frames. */
  function fitPoints(S) {
    var out = [];
    function add(pts, pose, o) {
      for (var i = 0; i + 2 < pts.length; i += 3) out.push(pose ? transform(pose, o, pts, i) : [pts[i], pts[i + 1], pts[i + 2]]);
    }
    function addBody(b, pose, o) {
      b.lines.concat(b.fills).forEach((l) => add(l.pts, pose, o));
      b.markers.concat(b.labels).forEach((m) => add(m.pt, pose, o));
    }
    S.bodies.forEach((b) => b.slot < 0 && addBody(b, null, 0));
    S.neutral.forEach((l) => add(l.pts, null, 0));
    var moving = S.bodies.some((b) => b.slot >= 0);
    if (moving && !(S.F && S.poses)) {
      // No frames (live use): the bounds' corners stand for the moving bodies.
      for (var c = 0; c < 8; c++) out.push([S.bounds[c & 1][0], S.bounds[(c >> 1) & 1][1], S.bounds[(c >> 2) & 1][2]]);
      return out;
    }
    var n = Math.min(S.F, 12);
    for (var j = 0; j < n; j++) {
      var k = n > 1 ? Math.round((j * (S.F - 1)) / (n - 1)) : 0;
      S.bodies.forEach((b) => b.slot >= 0 && addBody(b, S.poses, (k * S.M + b.slot) * 12));
    }
    return out.length ? out : [S.bounds[0], S.bounds[1]];
  }

  /** Grid spacing (m) for a floor span: about 6-16 lines across. */
  function gridStep(span) {
    if (span > 6) return 1;
    if (span > 2) return 0.5;
    if (span > 0.8) return 0.25;
    return 0.1;
  }

  /** The floor grids (segments [x0, y0, z0, x1, y1, z1]) at the scene's lowest point (largest z: z is down). */
  function floorGrids(S) {
    var span = Math.max(S.bounds[1][0] - S.bounds[0][0], S.bounds[1][1] - S.bounds[0][1], 0.2), step = gridStep(span);
    var gx0 = Math.floor((S.bounds[0][0] - 0.08 * span) / step) * step;
    var gx1 = Math.ceil((S.bounds[1][0] + 0.08 * span) / step) * step;
    var gy0 = Math.floor((S.bounds[0][1] - 0.08 * span) / step) * step;
    var gy1 = Math.ceil((S.bounds[1][1] + 0.08 * span) / step) * step, gz = S.bounds[1][2], floor = [];
    for (var gxv = gx0; gxv <= gx1 + 1e-9; gxv += step) floor.push([gxv, gy0, gz, gxv, gy1, gz]);
    for (var gyv = gy0; gyv <= gy1 + 1e-9; gyv += step) floor.push([gx0, gyv, gz, gx1, gyv, gz]);
    // Pilot's view: a wider floor, so that the horizon-like grid shows the platform's roll and pitch.
    var big = [], bstep = step * 2, bx0 = Math.floor((S.target[0] - 3 * span) / bstep) * bstep;
    var by0 = Math.floor((S.target[1] - 3 * span) / bstep) * bstep, bn = Math.ceil((6 * span) / bstep);
    for (var bi = 0; bi <= bn; bi++) {
      big.push([bx0 + bi * bstep, by0, gz, bx0 + bi * bstep, by0 + bn * bstep, gz]);
      big.push([bx0, by0 + bi * bstep, gz, bx0 + bn * bstep, by0 + bi * bstep, gz]);
    }
    var caption = "grid " + (step < 1 ? step.toString().replace(/^0/, "0") : step) + " m";
    return { span: span, step: step, floor: floor, big: big, caption: caption };
  }

  global.MotionbaseSceneGeometry = {
    flatten: flatten,
    decode: decode,
    sub: sub,
    dot: dot,
    cross: cross,
    norm: norm,
    unit: unit,
    rotate: rotate,
    transform: transform,
    matMul: matMul,
    matTMul: matTMul,
    rotLog: rotLog,
    rotExp: rotExp,
    compile: compile,
    fitPoints: fitPoints,
    floorGrids: floorGrids,
  };
})(typeof window !== "undefined" ? window : this);
