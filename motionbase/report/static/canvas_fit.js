/* canvas_fit.js: a canvas's backing store kept at its CSS size times the device pixel ratio.
 *
 * Needs nothing loaded before it.  Loaded before scene3d.js and attitude.js, which both draw through it.
 * Plain JavaScript, no library and no module system.
 *
 *   var box = MotionbaseCanvas.fit(canvas, redraw);  // observes the canvas; call box.resize() once, to start
 *   box.width, box.height (CSS px), box.ratio (device px per CSS px)
 *
 * box.resize() measures the canvas and, when its size or the pixel ratio changed, sizes the backing store
 * (and pins the CSS size of a canvas sized only by its width/height attributes, which would otherwise grow
 * with it); then it calls onSize, unless the canvas is hidden and was sized before.
 */
(function (global) {
  "use strict";

  function measure(canvas) {
    var rect = canvas.getBoundingClientRect();
    return [rect.width, rect.height];
  }

  function fit(canvas, onSize) {
    var box = { width: 0, height: 0, ratio: 1, resize: resize };

    function resize() {
      var s = measure(canvas), ratio = global.devicePixelRatio || 1;
      if (!(s[0] > 0 && s[1] > 0)) {
        if (box.width) return; // hidden (display: none): keep the last size until it shows again
        s = [canvas.width || 300, canvas.height || 150];
      }
      var same = Math.abs(s[0] - box.width) < 0.5 && Math.abs(s[1] - box.height) < 0.5 && ratio === box.ratio;
      if (!(same && canvas.width > 0)) {
        box.width = Math.max(1, s[0]);
        box.height = Math.max(1, s[1]);
        box.ratio = ratio;
        canvas.width = Math.round(box.width * ratio);
        canvas.height = Math.round(box.height * ratio);
        // A canvas sized only by its width/height attributes grows with its backing store: pin its CSS size.
        var after = measure(canvas);
        if (Math.abs(after[0] - box.width) > 0.5 || Math.abs(after[1] - box.height) > 0.5) {
          canvas.style.width = box.width + "px";
          canvas.style.height = box.height + "px";
        }
      }
      if (onSize) onSize(box);
    }

    if (typeof ResizeObserver !== "undefined") {
      new ResizeObserver(function () {
        resize();
      }).observe(canvas);
    }
    return box;
  }

  global.MotionbaseCanvas = { fit: fit, version: 1 };
})(typeof window !== "undefined" ? window : this);
