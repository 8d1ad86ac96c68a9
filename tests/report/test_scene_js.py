"""The browser renderers (scene3d.js, attitude.js) in headless Chromium: what they draw, where, and how fast.

The page under test inlines the scripts (:func:`motionbase.report.assets.scene_scripts`, as the report and the
dashboard do) and a SCENE built by :func:`motionbase.report.scene.build_scene` from a real rig's motion.  The
checks read the canvas's pixels, the texts the renderer says it drew and its projection, so a mirrored camera,
a hidden label or a dead interaction fails here.
"""

import json
import re
import time

import numpy as np
import pytest
from browser import Browser, find_chromium

from motionbase.report.assets import scene_scripts, static_text
from motionbase.report.content import RigMotion, RotaryMotion
from motionbase.report.scene import (
    build_scene,
    decode_typed,
    rotary_frame,
    rotary_scene_geometry,
    stewart_frame,
    stewart_scene_geometry,
)

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(find_chromium() is None, reason="no chromium binary (set MOTIONBASE_CHROMIUM)"),
]

W, H = 800, 560  # the rig canvas, CSS px
AW, AH = 220, 300  # the attitude canvas
PRESETS = ("iso", "front", "side", "top", "pilot")

# Page helpers: a digest and a copy of a canvas's pixels, the share of pixels two copies differ in, a pixel.
HELPERS = """
window.snaps = {};
function snap(id, name) {
  var c = document.getElementById(id);
  var d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
  snaps[name] = new Uint8ClampedArray(d);
  var h = 2166136261;
  for (var i = 0; i < d.length; i += 4) { h ^= d[i] | (d[i + 1] << 8) | (d[i + 2] << 16); h = Math.imul(h, 16777619); }
  return h >>> 0;
}
function differ(a, b) {
  var x = snaps[a], y = snaps[b], n = 0;
  if (x.length !== y.length) return 1;
  for (var i = 0; i < x.length; i += 4) if (x[i] !== y[i] || x[i + 1] !== y[i + 1] || x[i + 2] !== y[i + 2]) n++;
  return n / (x.length / 4);
}
function box(id, l) {  // the pixels of a drawn label's box (CSS px in, device px read)
  var c = document.getElementById(id), s = c.width / c.getBoundingClientRect().width;
  return c.getContext('2d').getImageData(Math.round((l.x - l.width / 2) * s), Math.round((l.y - l.height / 2) * s),
    Math.max(1, Math.round(l.width * s)), Math.max(1, Math.round(l.height * s))).data;
}
function whiteAndDark(id, l) {
  var d = box(id, l), white = 0, dark = 0;
  for (var i = 0; i < d.length; i += 4) {
    var v = d[i] + d[i + 1] + d[i + 2];
    if (v > 740) white++;
    if (v < 200) dark++;
  }
  return [white, dark];
}
function countNear(id, rgb, tol) {
  var c = document.getElementById(id), d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data, n = 0;
  for (var i = 0; i < d.length; i += 4)
    if (Math.abs(d[i] - rgb[0]) < tol && Math.abs(d[i + 1] - rgb[1]) < tol && Math.abs(d[i + 2] - rgb[2]) < tol) n++;
  return n;
}
function pixel(id, x, y) {
  var c = document.getElementById(id), s = c.width / c.getBoundingClientRect().width;
  return Array.from(c.getContext('2d').getImageData(Math.round(x * s), Math.round(y * s), 1, 1).data);
}
"""


def _motion(rig, amplitude=1.0, duration=6.0, rate=100.0, offset=(0.0,) * 6):
    """A run that moves every leg: surge, sway, heave and all three rotations, out of phase."""
    t = np.arange(int(duration * rate) + 1) / rate
    w = 2 * np.pi * t / duration
    pose = amplitude * np.column_stack(
        [0.12 * np.sin(w), 0.08 * np.sin(2 * w), 0.05 * np.sin(3 * w), 0.08 * np.sin(w + 1), 0.06 * np.sin(2 * w + 2),
         0.10 * np.sin(w + 3)]
    )  # fmt: skip
    return RigMotion(rig, t, pose + np.asarray(offset))


def _page_html(scene: dict) -> str:
    scripts = "".join(f"<script>{static_text(name)}</script>\n" for name in scene_scripts(attitude=True))
    return f"""<!doctype html>
<html><head><meta charset="utf-8"><title>scene3d test</title>
<style>body {{ margin: 0; font: 13px sans-serif; }} canvas {{ display: block; }}</style></head>
<body>
<canvas id="rig" style="width:{W}px;height:{H}px"></canvas>
<canvas id="ai" style="width:{AW}px;height:{AH}px"></canvas>
<div style="height:3000px">tall, so that the page can scroll</div>
{scripts}<script>{HELPERS}</script>
<script>
window.SCENE = {json.dumps(scene)};
window.view = MotionbaseScene.create(document.getElementById("rig"), SCENE, {{camera: "iso"}});
window.ai = MotionbaseAttitude.create(document.getElementById("ai"));
</script>
</body></html>"""


@pytest.fixture(scope="module")
def scene(electric):
    return build_scene(_motion(electric))


@pytest.fixture(scope="module")
def small_scene(electric):
    """The same run at 3 % of its amplitude, 1 cm and 0.5° off neutral: hard to see without magnification."""
    return build_scene(_motion(electric, amplitude=0.03, offset=(0.01, 0, 0, 0, np.radians(0.5), 0)))


@pytest.fixture(scope="module")
def browser():
    with Browser.launch() as b:
        yield b


@pytest.fixture(scope="module")
def page_path(scene, tmp_path_factory):
    path = tmp_path_factory.mktemp("scene3d") / "scene.html"
    path.write_text(_page_html(scene), encoding="utf-8")
    return path


@pytest.fixture
def page(browser, page_path):
    page = browser.open(page_path.as_uri(), width=1100, height=800)
    yield page
    assert page.console_errors() == []
    page.send("Page.close")


def _labels(page) -> dict[str, dict]:
    return {d["text"]: d for d in page.evaluate("view.drawnLabels()")}


def _overlapping(labels: list[dict]) -> list[tuple[str, str]]:
    """Pairs of drawn texts whose boxes overlap."""
    pairs = []
    for i, a in enumerate(labels):
        for b in labels[i + 1 :]:
            apart_x = abs(a["x"] - b["x"]) >= (a["width"] + b["width"]) / 2
            apart_y = abs(a["y"] - b["y"]) >= (a["height"] + b["height"]) / 2
            if not (apart_x or apart_y):
                pairs.append((a["text"], b["text"]))
    return pairs


def _inside(label: dict) -> bool:
    return (
        label["x"] - label["width"] / 2 >= 0
        and label["x"] + label["width"] / 2 <= W
        and label["y"] - label["height"] / 2 >= 0
        and label["y"] + label["height"] / 2 <= H
    )


# ----------------------------------------------------------------------------- frames


def test_every_frame_draws_and_the_picture_moves(page, scene):
    frames = page.evaluate("view.frameCount")
    assert frames == scene["frames"]["t"]["shape"][0] > 100
    before = page.evaluate("view.draws")
    page.evaluate("for (var k = 0; k < view.frameCount; k++) view.show(k)")
    assert page.evaluate("view.draws") - before == frames
    page.evaluate("view.show(0); snap('rig', 'a'); view.show(view.frameCount >> 2); snap('rig', 'b')")
    assert page.evaluate("differ('a', 'b')") > 0.002
    page.evaluate("view.show(0); snap('rig', 'c')")
    assert page.evaluate("differ('a', 'c')") == 0  # a frame's picture depends on the frame only


def test_show_state_draws_the_same_picture_as_show(page, scene):
    """The live dashboard's path (plain arrays of one frame) and the report's path agree pixel for pixel."""
    k = 137
    poses = decode_typed(scene["frames"]["poses"])[k].ravel().tolist()
    use = decode_typed(scene["frames"]["use"])[k].tolist()
    value = decode_typed(scene["frames"]["value"])[k].tolist()
    page.evaluate(f"view.show({k}); snap('rig', 'shown')")
    state = json.dumps({"poses": poses, "use": use, "value": value})
    page.evaluate(f"view.show(0); view.showState({state}); snap('rig', 'state')")
    assert page.evaluate("differ('shown', 'state')") == 0
    page.evaluate(
        f"var s = {state}; view.showState({{poses: new Float32Array(s.poses), use: new Float32Array(s.use)}})"
    )


def test_labels_axes_and_numbers_are_drawn_inside_the_canvas(page):
    for cam in PRESETS:
        page.evaluate(f"view.setCamera('{cam}'); view.show(40)")
        labels = _labels(page)
        wanted = {"x forward", "y right", "z down"} | (set() if cam == "pilot" else {str(j) for j in range(1, 7)})
        assert wanted <= set(labels), (cam, sorted(labels))
        outside = [t for t, d in labels.items() if not _inside(d)]
        assert outside == [], (cam, outside)
        # No two texts overlap (the review found the z title cut off and a number hidden).
        assert _overlapping(page.evaluate("view.drawnLabels()")) == [], cam
    assert "grid 0.5 m" in labels or "grid 0.25 m" in labels


def test_every_camera_preset_gives_its_own_picture(page):
    digests = {}
    for cam in PRESETS:
        digests[cam] = page.evaluate(f"view.setCamera('{cam}'); view.show(60); snap('rig', '{cam}')")
        assert page.evaluate("view.camera") == cam
    assert len(set(digests.values())) == len(PRESETS), digests


def test_camera_presets_are_not_mirrored(page, electric):
    """Where the rig's joints land on screen, per preset, worked out from {B} (x forward, y right, z down).

    top: from above, forward up the screen → the joint furthest right (+y) is right of the one furthest
    left, the one furthest forward is highest.  front: from ahead looking aft → the aircraft's right is on
    the viewer's left, and up (−z) is up.  side: from the right → forward is to the right.
    """
    base = electric.base_joints
    right, left = str(int(np.argmax(base[:, 1])) + 1), str(int(np.argmin(base[:, 1])) + 1)
    fore, aft = str(int(np.argmax(base[:, 0])) + 1), str(int(np.argmin(base[:, 0])) + 1)
    head_up = electric.neutral_position + electric.reference_point  # the pilot's head, above the base

    def where(cam):
        page.evaluate(f"view.setCamera('{cam}'); view.show(0)")
        return _labels(page), page.evaluate(f"view.project({json.dumps(head_up.tolist())})")

    labels, _ = where("top")
    assert labels[right]["x"] > W / 2 > labels[left]["x"]
    assert labels[fore]["y"] < H / 2 < labels[aft]["y"]
    labels, head = where("front")
    assert labels[right]["x"] < W / 2 < labels[left]["x"]
    assert head[1] < min(labels[j]["y"] for j in "123456")
    labels, head = where("side")
    assert labels[fore]["x"] > W / 2 > labels[aft]["x"]
    assert head[1] < min(labels[j]["y"] for j in "123456")
    # The axis triad agrees: in the top view "y right" is right of "x forward", in the front view left of it.
    page.evaluate("view.setCamera('top')")
    labels = _labels(page)
    assert labels["y right"]["x"] > labels["x forward"]["x"] and labels["x forward"]["y"] < labels["y right"]["y"]
    page.evaluate("view.setCamera('front')")
    labels = _labels(page)
    assert labels["y right"]["x"] < labels["x forward"]["x"]
    assert labels["z down"]["y"] > labels["y right"]["y"]


def test_orbit_presets_fit_the_rig_to_the_canvas(page, scene):
    """The fitted distance makes the rig fill most (not more than ~85 %) of the canvas in its tighter direction."""
    pose = decode_typed(scene["frames"]["poses"])[0, 0].astype(float)
    R, p = pose[:9].reshape(3, 3), pose[9:]
    base = [q for line in scene["bodies"][0]["lines"] for q in line["points"]]
    plat = [(R @ np.asarray(q) + p).tolist() for m in scene["bodies"][1]["markers"] for q in [m["point"]]]
    for cam in ("iso", "front", "side", "top"):
        page.evaluate(f"view.setCamera('{cam}'); view.show(0)")
        xy = np.array(page.evaluate(f"{json.dumps(base + plat)}.map((q) => view.project(q))"))
        span = (xy.max(axis=0) - xy.min(axis=0)) / [W, H]
        assert 0.55 < span.max() < 0.88, (cam, span)


def test_pilot_camera_rides_with_the_platform(page, scene):
    """From the pilot's eye the floor moves when the platform moves, and it is a different view from the orbit ones."""
    poses = decode_typed(scene["frames"]["poses"])[:, 0, :]
    k_far = int(np.argmax(np.linalg.norm(poses[:, 9:] - poses[0, 9:], axis=1)))
    page.evaluate(f"view.setCamera('pilot'); view.show(0); snap('rig', 'p0'); view.show({k_far}); snap('rig', 'p1')")
    page.evaluate(f"view.setCamera('iso'); view.show(0); snap('rig', 'i0'); view.show({k_far}); snap('rig', 'i1')")
    # The base is fixed in {B}: in the orbit view most of the picture stays; from the moving eye, much more changes.
    assert page.evaluate("differ('p0', 'p1')") > page.evaluate("differ('i0', 'i1')")


def test_legs_in_front_of_the_platform_are_drawn_over_it(page, scene):
    """Painter's order: a leg nearer the camera than the plate shows its own colour, untinted by the plate."""
    page.evaluate("view.setCamera('iso'); view.show(0)")
    use = decode_typed(scene["frames"]["use"])[0]
    pose = decode_typed(scene["frames"]["poses"])[0, 0]
    R, p = pose[:9].reshape(3, 3), pose[9:]
    toward_eye = np.asarray(scene["cameras"]["iso"]["direction"], dtype=float)
    colours = page.evaluate(f"{json.dumps(use.tolist())}.map(MotionbaseScene.useColour)")
    checked = 0
    for j, link in enumerate(scene["links"]):
        a, b = np.asarray(link["from"][1]), R @ np.asarray(link["to"][1]) + p
        mid = (a + b) / 2
        if (mid - p) @ toward_eye <= 0.05:
            continue  # behind the plate (or level with it): it may be seen through the translucent plate
        xy = page.evaluate(f"view.project({json.dumps(mid.tolist())})")
        got = page.evaluate(f"pixel('rig', {xy[0]}, {xy[1]})")[:3]
        want = [int(v) for v in re.findall(r"\d+", colours[j])]
        assert max(abs(g - w) for g, w in zip(got, want, strict=True)) < 12, (j + 1, got, want)
        checked += 1
    assert checked >= 2
    # ... and a leg behind the plate, where the plate covers it, is seen through the plate (tinted).
    plate = [R @ np.asarray(q) + p for q in scene["bodies"][1]["fills"][0]["points"]]
    poly = np.array([page.evaluate(f"view.project({json.dumps(q.tolist())})") for q in plate])
    tinted = 0
    for j, link in enumerate(scene["links"]):
        a, b = np.asarray(link["from"][1]), R @ np.asarray(link["to"][1]) + p
        for frac in (0.6, 0.7, 0.8, 0.9):
            q = a + frac * (b - a)
            if (q - p) @ toward_eye >= -0.05:
                continue
            xy = np.array(page.evaluate(f"view.project({json.dumps(q.tolist())})"))
            if not _inside_polygon(xy, poly):
                continue
            got = page.evaluate(f"pixel('rig', {xy[0]}, {xy[1]})")[:3]
            want = [int(v) for v in re.findall(r"\d+", colours[j])]
            assert max(abs(g - w) for g, w in zip(got, want, strict=True)) > 12, (j + 1, frac, got, want)
            tinted += 1
    assert tinted >= 1


def _inside_polygon(pt: np.ndarray, poly: np.ndarray) -> bool:
    """Ray casting, with a 4 px margin inside the edges (anti-aliasing)."""
    inside = False
    n = len(poly)
    for i in range(n):
        (x0, y0), (x1, y1) = poly[i], poly[(i + 1) % n]
        if (y0 > pt[1]) != (y1 > pt[1]) and pt[0] < x0 + (pt[1] - y0) * (x1 - x0) / (y1 - y0):
            inside = not inside
    if not inside:
        return False
    for i in range(n):
        e = poly[(i + 1) % n] - poly[i]
        w = pt - poly[i]
        d = abs(e[0] * w[1] - e[1] * w[0]) / np.linalg.norm(e)
        if d < 4:
            return False
    return True


def test_a_label_under_the_platform_is_drawn_over_it(browser, scene, tmp_path):
    """A base label right under the (translucent) platform keeps its white halo and dark text in the top view."""
    scene = json.loads(json.dumps(scene))
    scene["bodies"][0]["labels"].append({"point": [0.0, 0.3, 0.0], "text": "under"})
    path = tmp_path / "under.html"
    path.write_text(_page_html(scene), encoding="utf-8")
    page = browser.open(path.as_uri(), width=1100, height=800)
    page.evaluate("view.setCamera('top'); view.show(0)")
    label = _labels(page)["under"]
    box = page.evaluate(f"whiteAndDark('rig', {json.dumps(label)})")
    assert box[0] > 10 and box[1] > 10, box
    # And it is under the plate: just beside the box the plate's blue shows.
    beside = page.evaluate(f"pixel('rig', {label['x']}, {label['y'] + label['height']})")
    assert beside[2] > beside[0] + 40, beside
    page.send("Page.close")


def test_actuator_numbers_are_never_hidden(page):
    """Every number is drawn after all legs and plates: dark text pixels inside each number's box, in every view."""
    for cam in ("iso", "front", "side", "top"):
        for k in (0, 150):
            page.evaluate(f"view.setCamera('{cam}'); view.show({k})")
            labels = _labels(page)
            for j in "123456":
                assert page.evaluate(f"whiteAndDark('rig', {json.dumps(labels[j])})[1]") >= 4, (cam, k, j)


def test_stroke_end_marks_are_drawn_on_each_leg_line(page, scene):
    """A dark crossbar at the minimum and the maximum length from the base joint, along each leg."""
    page.evaluate("view.setCamera('front'); view.show(0)")
    pose = decode_typed(scene["frames"]["poses"])[0, 0]
    R, p = pose[:9].reshape(3, 3), pose[9:]
    found = 0
    for link in scene["links"]:
        a = np.asarray(link["from"][1])
        u = R @ np.asarray(link["to"][1]) + p - a
        u /= np.linalg.norm(u)
        for length in link["stroke"]:
            xy = page.evaluate(f"view.project({json.dumps((a + length * u).tolist())})")
            dark = page.evaluate(
                "(() => { var n = 0; for (var dx = -2; dx <= 2; dx++) for (var dy = -2; dy <= 2; dy++) {"
                f" var q = pixel('rig', {xy[0]} + dx, {xy[1]} + dy); if (q[0] + q[1] + q[2] < 250) n++; }}"
                " return n; })()"
            )
            found += dark > 0
    assert found >= 11  # 12 marks; one may hide under a nearer leg's line


def test_rotary_rig_with_its_reference_ghost(browser, tmp_path):
    """The 3-DOF rotary rig: three nested moving bodies, the reference drawn as a dashed grey ghost."""
    t = np.linspace(0.0, 8.0, 401)
    angles = np.column_stack([0.3 * np.sin(t), 0.2 * np.sin(2 * t), 0.8 * np.sin(0.5 * t)])
    lim = np.radians([40.0, 30.0, 170.0])
    pages = {}
    for name, ref in (("plain", None), ("ghost", angles + np.radians([8.0, -6.0, 15.0]))):
        path = tmp_path / f"rotary-{name}.html"
        path.write_text(_page_html(build_scene(RotaryMotion(t, angles, -lim, lim, reference=ref))), encoding="utf-8")
        pages[name] = browser.open(path.as_uri(), width=1100, height=800)
    for name, page in pages.items():
        page.evaluate("view.setCamera('side'); view.show(120)")
        labels = _labels(page)
        assert {"x forward", "y right", "z down"} <= set(labels) and all(_inside(d) for d in labels.values())
        before = page.evaluate("view.draws")
        page.evaluate("for (var k = 0; k < view.frameCount; k++) view.show(k)")
        assert page.evaluate("view.draws") - before == page.evaluate("view.frameCount") == 401
    counts = {
        name: page.evaluate("view.show(120), countNear('rig', [154, 163, 173], 14)") for name, page in pages.items()
    }
    assert counts["ghost"] > counts["plain"] + 200, counts
    # From the helicopter's cockpit the world turns as the rig turns.
    page = pages["plain"]
    page.evaluate("view.setCamera('pilot'); view.show(0); snap('rig', 'a'); view.show(200); snap('rig', 'b')")
    assert page.evaluate("differ('a', 'b')") > 0.05
    for page in pages.values():
        assert page.console_errors() == []
        page.send("Page.close")


def test_live_geometry_rests_at_neutral_then_follows_states(browser, electric, tmp_path):
    """The dashboard's path: a scene without frames, then one state per message (Float32Array, as sent)."""
    lim = np.radians([40.0, 30.0, 170.0])
    cases = {
        "stewart": (
            stewart_scene_geometry(electric),
            lambda q: stewart_frame(electric, q),
            [0.05, -0.03, 0.02, 0.1, 0, 0],
        ),
        "rotary": (rotary_scene_geometry(-lim, lim), lambda q: rotary_frame(q, -lim, lim), [0.3, -0.2, 1.0]),
    }
    for name, (geometry, frame, q) in cases.items():
        path = tmp_path / f"live-{name}.html"
        path.write_text(_page_html(geometry), encoding="utf-8")
        page = browser.open(path.as_uri(), width=1100, height=800)
        assert page.evaluate("view.frameCount") == 0 and page.evaluate("view.draws") >= 1
        origin = "view.projectOnBody(1, [0, 0, 0])"
        rest = electric.neutral_position.tolist() if name == "stewart" else [0.0, 0.0, 0.0]
        assert np.allclose(page.evaluate(origin), page.evaluate(f"view.project({json.dumps(rest)})"), atol=0.01)
        state = frame(np.asarray(q, dtype=float))
        arrays = {k: np.asarray(v, dtype=np.float32).ravel().tolist() for k, v in state.items()}
        draws = page.evaluate("view.draws")
        page.evaluate(f"window.S = {json.dumps(arrays)}")
        page.evaluate("view.showState({poses: new Float32Array(S.poses), value: new Float32Array(S.value),"
                      " use: S.use && new Float32Array(S.use)})")  # fmt: skip
        assert page.evaluate("view.draws") == draws + 1
        corner = [0.3, 0.2, 0.1]  # a point in body 1's frame lands where the state's pose puts it
        R, p = np.asarray(arrays["poses"][:9]).reshape(3, 3), np.asarray(arrays["poses"][9:12])
        want = page.evaluate(f"view.project({json.dumps((R @ corner + p).tolist())})")
        assert np.allclose(page.evaluate(f"view.projectOnBody(1, {corner})"), want, atol=0.01)
        labels = _labels(page)
        assert {"x forward", "y right", "z down"} <= set(labels) and all(_inside(d) for d in labels.values())
        if name == "stewart":
            assert {str(j) for j in range(1, 7)} <= set(labels)
        assert page.console_errors() == []
        page.send("Page.close")


# ----------------------------------------------------------------------------- interaction


def test_wheel_zooms_over_the_canvas_only_and_does_not_scroll_the_page(page):
    # A wheel beside the canvas scrolls the page as usual (so a page that did not scroll is telling).
    page.wheel(W + 100, H / 2, 240)
    page.wait_for("window.scrollY > 0", timeout=5)
    page.evaluate("window.scrollTo(0, 0)")
    page.wait_for("window.scrollY === 0", timeout=5)
    page.evaluate("view.setCamera('iso'); view.show(10); snap('rig', 'w0')")
    page.wheel(W / 2, H / 2, 240)
    page.wheel(W / 2, H / 2, 240)
    time.sleep(0.6)  # a scroll, if the wheel leaked to the page, lands within a few frames
    assert page.evaluate("window.scrollY") == 0
    page.evaluate("view.show(10); snap('rig', 'w1')")
    assert page.evaluate("differ('w0', 'w1')") > 0.01
    assert page.evaluate("view.camera") == "iso"  # zooming keeps the preset


def test_drag_orbits_and_double_click_resets(page):
    page.evaluate("view.setCamera('side'); view.show(20); snap('rig', 'd0')")
    page.drag(W / 2, H / 2, W / 2 + 120, H / 2 + 40)
    assert page.evaluate("view.camera") == "free"
    page.evaluate("snap('rig', 'd1')")
    assert page.evaluate("differ('d0', 'd1')") > 0.01
    labels = _labels(page)
    assert {"x forward", "y right", "z down"} <= set(labels)
    page.double_click(W / 2, H / 2)
    assert page.evaluate("view.camera") == "side"
    page.evaluate("snap('rig', 'd2')")
    assert page.evaluate("differ('d0', 'd2')") == 0
    # The side nearest the viewer (from the right: +y of the target) follows the mouse, as if grabbed.
    near = "(() => { var t = SCENE.target; return view.project([t[0], t[1] + 0.8, t[2]]); })()"
    for (dx, dy), axis, sign in (((40, 0), 0, 1), ((-40, 0), 0, -1), ((0, 40), 1, 1), ((0, -40), 1, -1)):
        page.evaluate("view.setCamera('side')")
        before = page.evaluate(near)
        page.drag(W / 2, H / 2, W / 2 + dx, H / 2 + dy)
        assert sign * (page.evaluate(near)[axis] - before[axis]) > 10, (dx, dy)


def test_hover_on_a_leg_explains_it(page, scene):
    k = 75
    page.evaluate(f"view.setCamera('iso'); view.show({k})")
    value = decode_typed(scene["frames"]["value"])[k]
    use = decode_typed(scene["frames"]["use"])[k]
    j = 3  # actuator 4
    link = scene["links"][j]
    a, b = (page.evaluate(f"view.projectOnBody({body}, {json.dumps(p)})") for body, p in (link["from"], link["to"]))
    rect = page.evaluate(
        "(() => { var r = document.getElementById('rig').getBoundingClientRect(); return [r.left, r.top]; })()"
    )
    x, y = rect[0] + 0.4 * a[0] + 0.6 * b[0], rect[1] + 0.4 * a[1] + 0.6 * b[1]
    page.hover(x, y)
    tip = page.wait_for("(() => { var t = document.querySelector('.mb-scene-tip');"
                        " return t && t.style.display !== 'none' && t.textContent; })()", timeout=5)  # fmt: skip
    assert tip == f"actuator 4: {value[j]:.3f} m, {round(100 * use[j])} % of stroke"
    page.hover(5, H - 5)  # away from every leg: the tip goes
    assert page.evaluate("document.querySelector('.mb-scene-tip').style.display") == "none"


def test_magnify_makes_a_small_motion_visible(browser, small_scene, tmp_path):
    path = tmp_path / "small.html"
    path.write_text(_page_html(small_scene), encoding="utf-8")
    page = browser.open(path.as_uri(), width=1100, height=800)
    k = int(np.argmax(np.abs(decode_typed(small_scene["frames"]["poses"])[:, 0, 9])))
    page.evaluate(f"view.setCamera('front'); view.show(0); snap('rig', 'n1'); view.show({k}); snap('rig', 'k1')")
    page.evaluate(f"view.setMagnify(5); view.show(0); snap('rig', 'n5'); view.show({k}); snap('rig', 'k5')")
    assert page.evaluate("differ('k1', 'k5')") > 0.005  # the same frame, drawn magnified, is another picture
    assert "motion ×5" in _labels(page)
    # The head (on the platform) moves 5 times as far on screen under ×5 (front view: nearly orthographic).
    head = json.dumps(small_scene["cameras"]["pilot"]["eye"])
    get = f"(view.show(0), view.projectOnBody(1, {head})).concat((view.show({k}), view.projectOnBody(1, {head})))"
    h5 = np.array(page.evaluate(get))
    page.evaluate("view.setMagnify(1)")
    h1 = np.array(page.evaluate(get))
    assert "motion ×1" not in _labels(page) and not any(t.startswith("motion") for t in _labels(page))
    d1, d5 = np.linalg.norm(h1[2:] - h1[:2]), np.linalg.norm(h5[2:] - h5[:2])
    print(f"\nsmall motion: the pilot's head moves {d1:.2f} px on screen, {d5:.2f} px under ×5")
    assert d1 > 0.3 and d5 == pytest.approx(5 * d1, rel=0.2), (d1, d5)
    assert page.console_errors() == []
    page.send("Page.close")


def test_magnification_is_about_neutral(browser, small_scene, electric, tmp_path):
    """×m: p' = p0 + m (p − p0) and R' = exp(m log R) about the neutral pose (identity, rig.neutral_position).

    The run starts off neutral, so magnifying about the first frame instead would put the platform elsewhere.
    """
    from scipy.spatial.transform import Rotation

    path = tmp_path / "small.html"
    path.write_text(_page_html(small_scene), encoding="utf-8")
    page = browser.open(path.as_uri(), width=1100, height=800)
    poses = decode_typed(small_scene["frames"]["poses"])[:, 0, :].astype(float)
    p0 = np.asarray(electric.neutral_position, dtype=float)
    rim = np.asarray(small_scene["bodies"][1]["fills"][0]["points"][0], dtype=float)
    page.evaluate("view.setCamera('iso'); view.setMagnify(8)")
    for k in (0, 90, 200):
        R, p = poses[k, :9].reshape(3, 3), poses[k, 9:]
        Rm = Rotation.from_rotvec(8 * Rotation.from_matrix(R).as_rotvec()).as_matrix()
        want = Rm @ rim + p0 + 8 * (p - p0)
        got = page.evaluate(f"view.show({k}), view.projectOnBody(1, {json.dumps(rim.tolist())})")
        expect = page.evaluate(f"view.project({json.dumps(want.tolist())})")
        assert np.hypot(got[0] - expect[0], got[1] - expect[1]) < 0.5, (k, got, expect)
    assert page.console_errors() == []
    page.send("Page.close")


def test_high_dpi_canvas_is_crisp(page):
    page.send(
        "Emulation.setDeviceMetricsOverride", {"width": 1100, "height": 800, "deviceScaleFactor": 2, "mobile": False}
    )
    page.wait_for("devicePixelRatio === 2", timeout=5)
    page.evaluate("view.resize(); ai.resize()")
    size = page.evaluate(
        "(() => { var c = document.getElementById('rig'), r = c.getBoundingClientRect();"
        " return [c.width, c.height, r.width, r.height]; })()"
    )
    assert size == [2 * W, 2 * H, W, H]
    labels = _labels(page)
    assert {"x forward", "y right", "z down"} <= set(labels) and all(_inside(d) for d in labels.values())


def test_a_canvas_sized_by_its_attributes_or_hidden_keeps_its_size(browser, scene, tmp_path):
    html = _page_html(scene).replace(
        f'<canvas id="rig" style="width:{W}px;height:{H}px">', '<canvas id="rig" width="400" height="300">'
    )
    path = tmp_path / "attrs.html"
    path.write_text(html, encoding="utf-8")
    page = browser.open(path.as_uri(), width=1100, height=800)
    page.send(
        "Emulation.setDeviceMetricsOverride", {"width": 1100, "height": 800, "deviceScaleFactor": 2, "mobile": False}
    )
    page.wait_for("devicePixelRatio === 2", timeout=5)
    page.evaluate("view.show(3)")  # a draw notices the new pixel ratio
    size = "(() => { var c = document.getElementById('rig'), r = c.getBoundingClientRect();"
    size += " return [c.width, c.height, r.width, r.height]; })()"
    assert page.evaluate(size) == [800, 600, 400, 300]
    page.evaluate("document.getElementById('rig').style.display = 'none'; view.show(4)")
    page.evaluate("document.getElementById('rig').style.display = 'block'")
    page.wait_for("new Promise((ok) => requestAnimationFrame(() => requestAnimationFrame(() => ok(true))))")
    assert page.evaluate(size) == [800, 600, 400, 300]
    assert page.console_errors() == []
    page.send("Page.close")


def test_resize_follows_the_element(page):
    page.evaluate("var c = document.getElementById('rig'); c.style.width = '420px'; c.style.height = '320px'")
    page.wait_for("document.getElementById('rig').width === 420", timeout=5)
    for cam in PRESETS:
        page.evaluate(f"view.setCamera('{cam}'); view.setMagnify(3); view.show(100)")
        labels = page.evaluate("view.drawnLabels()")
        assert all(d["x"] + d["width"] / 2 <= 420 and d["y"] + d["height"] / 2 <= 320 for d in labels), cam
        assert _overlapping(labels) == [], cam


def test_draw_time(page):
    """Measured and printed (not asserted): the report needs well under 40 ms per pose for 25 poses/s.

    Canvas 2D records commands and rasterises later, so a one-pixel read after each show() forces the
    rasterisation into the measured time ("with raster"); "show() only" is the script's own cost.
    """
    script = (
        "(() => { var n = view.frameCount, t = [], c = document.getElementById('rig').getContext('2d');"
        " for (var k = 0; k < n; k++) { var t0 = performance.now(); view.show(k); %s t.push(performance.now() - t0); }"
        " t.sort((a, b) => a - b); return [t[n >> 1], t[Math.floor(n * 0.95)], t[n - 1], n]; })()"
    )
    for name, flush in (("show() only", ""), ("with raster", "c.getImageData(0, 0, 1, 1);")):
        ms = page.evaluate(script % flush, timeout=60)
        print(
            f"\nscene3d {name}: median {ms[0]:.2f} ms, p95 {ms[1]:.2f} ms, max {ms[2]:.2f} ms"
            f" over {ms[3]} frames ({W}x{H} CSS px)"
        )


# ----------------------------------------------------------------------------- attitude


def _sky(rgb) -> bool:
    return rgb[2] > rgb[0] + 40


def _ground(rgb) -> bool:
    return rgb[0] > rgb[2] + 40


def test_attitude_roll_tilts_the_horizon_the_right_way(page):
    """Right wing down (+roll): the horizon turns anticlockwise, ground fills the upper right, sky the upper left."""
    geo = page.evaluate("ai.geometry()")
    cx, cy, r = geo["cx"], geo["cy"], geo["r"]
    cy_page = cy + H  # the attitude canvas sits under the rig canvas
    ul, ur = (cx - 0.55 * r, cy - 0.2 * r), (cx + 0.55 * r, cy - 0.2 * r)

    def at(roll_deg, pitch_deg=0.0):
        page.evaluate(f"ai.draw({np.radians(roll_deg)}, {np.radians(pitch_deg)}, 0)")
        return [page.evaluate(f"pixel('ai', {x}, {y})")[:3] for x, y in (ul, ur)]

    left, right = at(0.0)
    assert _sky(left) and _sky(right)
    left, right = at(30.0)
    assert _sky(left) and _ground(right), (left, right)
    left, right = at(-30.0)
    assert _ground(left) and _sky(right), (left, right)
    # Nose up 10°: the horizon moves down, so just below the centre is sky; nose down: just above is ground.
    page.evaluate(f"ai.draw(0, {np.radians(10)}, 0)")
    assert _sky(page.evaluate(f"pixel('ai', {cx + 0.3 * r}, {cy + 0.15 * r})"))
    page.evaluate(f"ai.draw(0, {np.radians(-10)}, 0)")
    assert _ground(page.evaluate(f"pixel('ai', {cx + 0.3 * r}, {cy - 0.15 * r})"))
    assert cy_page > H


def test_attitude_readouts(page):
    page.evaluate(f"ai.draw({np.radians(12.34)}, {np.radians(-3.0)}, {np.radians(-90.0)})")
    texts = [d["text"] for d in page.evaluate("ai.drawnLabels()")]
    assert "roll +12.3°" in texts and "pitch -3.0°" in texts and "heading 270°" in texts
    assert "270°" in texts  # the boxed heading on the tape
    draws = page.evaluate("ai.draws")
    page.evaluate(f"ai.draw(0, 0, {np.radians(45)})")
    assert page.evaluate("ai.draws") == draws + 1
    assert "heading 045°" in [d["text"] for d in page.evaluate("ai.drawnLabels()")]
