"""Classical washout (paper 000 §3.2): filters, tilt coordination, washout, streaming."""

import math

import numpy as np
import pytest

from motionbase.cueing import filters
from motionbase.cueing import washout as w
from motionbase.cueing.filters import ContinuousFilter
from motionbase.errors import ConfigError, DataError
from motionbase.motion import STANDARD_GRAVITY as G
from motionbase.motion import VehicleMotion
from motionbase.rotations import angular_velocity_matrix, euler_rate_matrix, euler_to_matrix
from motionbase.vehicle.reference_point import at_reference_point

DT = 0.01
HP3 = ContinuousFilter.from_factors([[1, 0, 0], [1, 0]], [[1, 8.68, 9.61], [1, 0.2]])  # paper 000, printed
HP2 = ContinuousFilter((1, 0, 0), (1, 2.04, 1.0404))
LP2 = ContinuousFilter((1.0404,), (1, 2.04, 1.0404))
OFF = ContinuousFilter.zero()


@pytest.fixture(scope="module")
def paper():
    return w.load_washout("paper-000")


def motion(t, f=None, omega=None):
    n = t.size
    sf = np.tile([0.0, 0.0, -G], (n, 1)) if f is None else f
    om = np.zeros((n, 3)) if omega is None else omega
    return VehicleMotion(t, sf, om, np.zeros((n, 3)), np.zeros((n, 3)))


def only(translational=(OFF,) * 3, tilt=(OFF,) * 2, rotational=(OFF,) * 3):
    return w.ClassicalWashout("test", tuple(translational), tuple(tilt), tuple(rotational))


def sine_fit(t, y, omega):
    """Complex amplitude c with y ≈ Re(c e^{jωt}) + const (least squares)."""
    A = np.column_stack([np.cos(omega * t), -np.sin(omega * t), np.ones_like(t)])
    (a, b, _), *_ = np.linalg.lstsq(A, y, rcond=None)
    return a + 1j * b


def steady_window(omega, settle):
    period = 2 * math.pi / omega
    t = np.arange(0.0, settle + 2 * period, DT)
    return t, t >= settle


# ----------------------------------------------------------------------------- the filters as printed


def test_paper_preset_is_the_printed_filters(paper):
    s = 1j * np.array([0.1, 1.0, 3.0])
    for tf in paper.translational:
        np.testing.assert_allclose(tf(s), s**2 / (s**2 + 8.68 * s + 9.61) * s / (s + 0.2), rtol=1e-12)
    for tf in paper.tilt:
        np.testing.assert_allclose(tf(s), 1.0404 / (s**2 + 2.04 * s + 1.0404), rtol=1e-12)
    for tf in paper.rotational:
        np.testing.assert_allclose(tf(s), s**2 / (s**2 + 2.04 * s + 1.0404), rtol=1e-12)
    assert paper.tilt_rate_limit == pytest.approx((math.radians(3.0),) * 2)


@pytest.mark.parametrize("omega", [0.1, 0.7, 2.0, 8.0])
def test_translational_frequency_response(omega):
    """x position, velocity, acceleration of a sinusoidal surge = H/(jω)², H/(jω), H of the analytic 3rd-order HP."""
    model = only(translational=(HP3, OFF, OFF))
    t, late = steady_window(omega, settle=60.0)
    f = np.tile([0.0, 0.0, -G], (t.size, 1))
    f[:, 0] = np.cos(omega * t)
    pm = w.run(model, motion(t, f))
    H = HP3(1j * omega)
    for y, expected in (
        (pm.acceleration[:, 0], H),
        (pm.velocity[:, 0], H / (1j * omega)),
        (pm.pose[:, 0], H / (1j * omega) ** 2),
    ):
        got = sine_fit(t[late], y[late], omega)
        assert abs(got - expected) <= 2e-3 * abs(expected)


@pytest.mark.parametrize("omega", [0.2, 1.0, 4.0, 10.0])
def test_rotational_frequency_response(omega):
    """Roll angle and rate of a sinusoidal roll rate = H/(jω) and H of the 2nd-order HP (T_s = I at zero pitch)."""
    model = only(rotational=(HP2, OFF, OFF))
    t, late = steady_window(omega, settle=30.0)
    om = np.zeros((t.size, 3))
    om[:, 0] = 0.05 * np.cos(omega * t)
    pm = w.run(model, motion(t, omega=om))
    amp = 0.05
    H = amp * HP2(1j * omega)
    for y, expected in ((pm.angular_velocity[:, 0], H), (pm.pose[:, 3], H / (1j * omega))):
        got = sine_fit(t[late], y[late], omega)
        assert abs(got - expected) <= 2e-3 * abs(expected)
    # ε = s·H of the rate feeds the input's own derivative through; the first-order hold takes it as the
    # slope over the last sample, so allow half a sample of lag on that term (|u̇| ω dt / 2).
    got = sine_fit(t[late], pm.angular_acceleration[late, 0], omega)
    expected = H * 1j * omega
    assert abs(got - expected) <= 2e-3 * abs(expected) + amp * omega**2 * DT / 2


@pytest.mark.parametrize("omega", [0.1, 1.0, 5.0])
def test_tilt_low_pass_frequency_response(omega):
    """The discretised low-pass (and its two derivative outputs) against 1.0404/(s²+2.04s+1.0404)."""
    bank = filters.filter_bank([LP2], DT)
    t, late = steady_window(omega, settle=30.0)
    u = np.cos(omega * t)
    x, up = np.zeros((1, bank.order)), np.zeros(1)
    y = np.empty((t.size, 3))
    for k in range(t.size):  # the scalar kernels, driven one sample at a time
        filters.advance_filter(bank.phi, bank.gamma_prev, bank.gamma_now, x, up, 0, u[k], np.empty(bank.order))
        udot = (u[k] - up[0]) / DT
        up[0] = u[k]
        y[k] = [filters.filter_output(bank.c, bank.du, bank.dv, x, 0, j, u[k], udot) for j in range(3)]
    H = LP2(1j * omega)
    for j in range(3):
        got = sine_fit(t[late], y[late, j], omega)
        assert abs(got - H * (1j * omega) ** j) <= 2e-3 * abs(H * (1j * omega) ** j)


# ----------------------------------------------------------------------------- tilt coordination


def test_sustained_surge_settles_to_pitch_tilt(paper):
    """A sustained forward acceleration a (scaled by K) gives nose-up pitch asin(Ka/g), no faster than 3 °/s."""
    K = paper.specific_force_gain[0]
    a = 4.0
    t = np.arange(0.0, 60.0, DT)
    f = np.tile([0.0, 0.0, -G], (t.size, 1))
    f[t >= 1.0, 0] = a
    pm = w.run(paper, motion(t, f))
    pitch = pm.pose[:, 4]
    target = math.asin(K * a / G)
    assert pitch[-1] == pytest.approx(target, abs=1e-4)
    assert target > 0  # nose up
    limit = math.radians(3.0)
    assert np.max(np.abs(np.diff(pitch))) / DT <= limit * (1 + 1e-9)
    assert np.max(np.abs(pm.angular_velocity[:, 1])) <= limit * (1 + 1e-9)
    # The unlimited low-pass would reach 90 % in ~4 s; the rate limit makes it take at least 0.9·target/limit.
    t90 = t[np.argmax(pitch >= 0.9 * target)] - 1.0
    assert t90 >= 0.9 * target / limit - DT
    cue = w.simulator_cue(pm)
    assert cue.specific_force[-1, 0] == pytest.approx(K * a, rel=1e-3)  # pressed into the seat back
    assert np.linalg.norm(cue.specific_force[-1]) == pytest.approx(G, rel=1e-6)


def test_sustained_sway_settles_to_roll_tilt(paper):
    """A sustained rightward specific force f_y is reproduced by rolling left, φ = −asin(f_y/g)."""
    t = np.arange(0.0, 60.0, DT)
    f = np.tile([0.0, 0.0, -G], (t.size, 1))
    f[t >= 1.0, 1] = 1.5
    pm = w.run(paper, motion(t, f))
    fy = paper.specific_force_gain[1] * 1.5
    assert pm.pose[-1, 3] == pytest.approx(-math.asin(fy / G), abs=1e-4)
    assert w.simulator_cue(pm).specific_force[-1, 1] == pytest.approx(fy, rel=1e-3)


def test_tilt_law_with_pitch_and_roll(paper):
    """Combined sustained f_x, f_y: θ = asin(f_x/g), φ = −asin(f_y/(g cosθ)); the tilted gravity reproduces both."""
    fx, fy = 2.0, -1.0
    t = np.arange(0.0, 80.0, DT)
    f = np.tile([fx, fy, -G], (t.size, 1))
    f[t < 1.0, :2] = 0.0
    pm = w.run(paper, motion(t, f))
    fx, fy = paper.specific_force_gain[0] * fx, paper.specific_force_gain[1] * fy
    th = math.asin(fx / G)
    assert pm.pose[-1, 4] == pytest.approx(th, abs=1e-4)
    assert pm.pose[-1, 3] == pytest.approx(-math.asin(fy / (G * math.cos(th))), abs=1e-4)
    np.testing.assert_allclose(w.simulator_cue(pm).specific_force[-1, :2], [fx, fy], rtol=2e-3)


# ----------------------------------------------------------------------------- washout


def test_acceleration_step_returns_platform_to_neutral(paper):
    """After a surge step the 3rd-order high-pass first moves the platform forward, then brings it back."""
    t = np.arange(0.0, 120.0, DT)
    f = np.tile([0.0, 0.0, -G], (t.size, 1))
    f[t >= 1.0, 0] = 1.0
    pm = w.run(paper, motion(t, f))
    x = pm.pose[:, 0]
    assert x.max() > 0.02  # the onset cue moves it forward
    assert abs(x[-1]) < 1e-3 * x.max()
    assert np.all(np.abs(pm.velocity[-100:]) < 1e-5)
    assert np.all(np.abs(pm.pose[-1, :3]) < 1e-4)


def test_second_order_translational_highpass_parks_at_a_over_omega_squared():
    """Final-value check of why the 3rd-order filter is needed: s²/(s²+2ζωs+ω²) leaves x = A/ω²."""
    hp = ContinuousFilter((1, 0, 0), (1, 8.68, 9.61))
    t = np.arange(0.0, 30.0, DT)
    f = np.tile([0.0, 0.0, -G], (t.size, 1))
    f[t >= 1.0, 0] = 1.0
    pm = w.run(only(translational=(hp, OFF, OFF)), motion(t, f))
    assert pm.pose[-1, 0] == pytest.approx(1.0 / 9.61, rel=1e-6)


def test_rest_in_one_g_stays_at_neutral():
    """Static gravity is not high-passed, even with a heave gain (scaling is about the 1-g rest value)."""
    model = w.load_washout("hexapod-typical")
    t = np.arange(0.0, 10.0, DT)
    pm = w.run(model, motion(t))
    for arr in (pm.pose, pm.velocity, pm.acceleration, pm.angular_velocity, pm.angular_acceleration):
        assert np.all(arr == 0.0)


def test_rotational_step_is_washed_out(paper):
    """A roll-rate step Ω gives roll Ω t e^{-1.02 t} (the inverse transform of Ω/(s+1.02)²), back to zero."""
    omega = 0.1
    t = np.arange(0.0, 30.0, DT)
    om = np.zeros((t.size, 3))
    om[t >= 1.0, 0] = omega
    pm = w.run(paper, motion(t, omega=om))
    tau = np.clip(t - 1.0, 0.0, None)
    expected = omega * tau * np.exp(-1.02 * tau)
    np.testing.assert_allclose(pm.pose[:, 3], expected, atol=omega * DT)
    assert pm.pose[:, 3].max() > 0.03
    assert abs(pm.pose[-1, 3]) < 1e-3 * pm.pose[:, 3].max()


# ----------------------------------------------------------------------------- kinematic consistency


def smooth_motion(n, seed, scale=1.0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * DT
    f = np.tile([0.0, 0.0, -G], (n, 1))
    om = np.zeros((n, 3))
    for j in range(3):
        for _ in range(4):
            w_, ph = rng.uniform(0.2, 3.0), rng.uniform(0, 2 * np.pi)
            f[:, j] += scale * rng.uniform(0.1, 0.6) * np.sin(w_ * t + ph)
            om[:, j] += scale * rng.uniform(0.01, 0.05) * np.sin(w_ * t + ph + 1.0)
    return motion(t, f, om)


def test_velocities_and_accelerations_are_derivatives_of_the_pose(paper):
    """Platform v, a, ω, ε against central differences of the pose (smooth input, tilt-rate limit inactive)."""
    vm = smooth_motion(4000, seed=3, scale=0.3)
    pm = w.run(paper, vm)
    assert np.max(np.abs(pm.angular_velocity[:, :2])) < math.radians(3.0)  # limiter not engaged

    def central(y):
        return (y[2:] - y[:-2]) / (2 * DT)

    inner = slice(1, -1)
    for y, dy in (
        (pm.pose[:, :3], pm.velocity),
        (pm.velocity, pm.acceleration),
        (pm.angular_velocity, pm.angular_acceleration),
    ):
        err = np.abs(central(y) - dy[inner])
        assert err.max() <= 2e-3 * np.abs(dy).max()
    R = euler_to_matrix(pm.pose[:, 3:])
    W = central(R) @ np.swapaxes(R[inner], 1, 2)  # Ṙ Rᵀ = skew(ω)
    omega_fd = np.stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], axis=1)
    assert np.abs(omega_fd - pm.angular_velocity[inner]).max() <= 2e-3 * np.abs(pm.angular_velocity).max()


def test_compiled_rotations_match_rotations_module(rng):
    angles = rng.uniform([-1, -1.2, -3], [1, 1.2, 3], size=(20, 3))
    R, e = np.empty((3, 3)), np.empty((3, 3))
    for a in angles:
        w._zyx(np.asarray(a, dtype=float), R, e)
        np.testing.assert_allclose(R, euler_to_matrix(a), atol=1e-15)
        np.testing.assert_allclose(e.T, angular_velocity_matrix(a), atol=1e-15)
        rates = rng.normal(size=3)
        np.testing.assert_allclose(
            w._euler_rates(a[0], a[1], *rates), euler_rate_matrix(a) @ rates, rtol=1e-12, atol=1e-14
        )


def test_simulator_cue_of_a_static_tilt():
    """f_sim = Rᵀ(a − g): a platform pitched nose-up at rest feels +g sinθ forward."""
    n, th = 5, 0.2
    pose = np.zeros((n, 6))
    pose[:, 4] = th
    still = np.zeros((n, 3))
    pm = w.PlatformMotion(np.arange(n) * DT, pose, still, still, still, still)
    cue = w.simulator_cue(pm)
    np.testing.assert_allclose(cue.specific_force, np.tile([G * math.sin(th), 0.0, -G * math.cos(th)], (n, 1)))


# ----------------------------------------------------------------------------- streaming


@pytest.mark.parametrize("preset", ["paper-000", "hexapod-typical"])
def test_streaming_equals_batch(preset):
    model = w.load_washout(preset)
    vm = smooth_motion(1500, seed=7, scale=3.0)  # large: limits and the tilt-rate limit engage
    pm, final = w.run(model, vm, return_state=True)
    state = w.initial_state(model, DT)
    inputs = np.concatenate([vm.specific_force, vm.angular_velocity], axis=1)
    tilt = []
    for k in range(len(vm)):
        state, s = w.step(model, state, inputs[k], DT)
        tilt.append(state.tilt)
        for name in ("pose", "velocity", "angular_velocity", "acceleration", "angular_acceleration"):
            np.testing.assert_array_equal(getattr(s, name), getattr(pm, name)[k])
    for a, b in zip(state, final, strict=True):
        np.testing.assert_array_equal(a, b)
    tilt_rate = np.abs(np.diff(np.array(tilt), axis=0)) / DT
    assert tilt_rate.max() == pytest.approx(math.radians(3.0))  # the rate limiter was active, never exceeded


def test_split_run_equals_one_run(paper):
    vm = smooth_motion(1000, seed=11)
    whole = w.run(paper, vm)
    first = VehicleMotion(
        vm.t[:400], vm.specific_force[:400], vm.angular_velocity[:400], vm.angular_acceleration[:400], vm.attitude[:400]
    )
    rest = VehicleMotion(
        vm.t[400:], vm.specific_force[400:], vm.angular_velocity[400:], vm.angular_acceleration[400:], vm.attitude[400:]
    )
    _, state = w.run(paper, first, return_state=True)
    second = w.run(paper, rest, state=state)
    np.testing.assert_array_equal(second.pose, whole.pose[400:])


def test_trimmed_climb_starts_in_steady_state(paper):
    """A constant climb specific force, trimmed: the tilt holds it from the first sample and nothing moves."""
    gamma = 0.08
    t = np.arange(0.0, 5.0, DT)
    f = np.tile([G * math.sin(gamma), 0.0, -G * math.cos(gamma)], (t.size, 1))
    pm = w.run(paper, motion(t, f), trim=True)
    tilt = math.asin(paper.specific_force_gain[0] * math.sin(gamma))
    np.testing.assert_allclose(pm.pose, np.tile([0, 0, 0, 0, tilt, 0], (t.size, 1)), atol=1e-12)
    np.testing.assert_allclose(pm.velocity, 0.0, atol=1e-12)


# ----------------------------------------------------------------------------- configuration


def write(tmp_path, text):
    p = tmp_path / "w.toml"
    p.write_text(text)
    return p


BASE = """
name = "t"
[translational.x]
num = [1, 0, 0, 0]
den = [[1, 8.68, 9.61], [1, 0.2]]
[translational.y]
omega_n = 2.0
zeta = 1.0
omega_b = 0.3
[translational.z]
enabled = false
[tilt.roll]
omega_n = 1.0
zeta = 1.0
[tilt.pitch]
num = [1.0404]
den = [1, 2.04, 1.0404]
rate_limit_deg_s = 2.0
[rotational.roll]
omega_n = 1.0
zeta = 1.0
[rotational.pitch]
omega_b = 0.5
[rotational.yaw]
num = [1, 0, 0]
den = [1, 2.04, 1.0404]
"""


def test_load_file_forms(tmp_path):
    m = w.load_washout(write(tmp_path, BASE))
    assert m.translational[0] == w.load_washout("paper-000").translational[0]
    assert m.translational[1](1j) == pytest.approx((1j) ** 3 / (((1j) ** 2 + 4j + 4) * (1j + 0.3)))
    assert m.translational[2].is_zero
    assert m.tilt_rate_limit == pytest.approx((math.radians(3.0), math.radians(2.0)))
    assert m.rotational[1](2j) == pytest.approx(2j / (2j + 0.5))


@pytest.mark.parametrize(
    "edit, field",
    [
        (("[tilt.pitch]", "[tilt.pitch]\nbogus = 1"), "tilt.pitch.bogus"),
        (("den = [1, 2.04, 1.0404]\nrate", "den = [1, -2.04, 1.0404]\nrate"), "tilt.pitch"),  # unstable
        (("num = [1, 0, 0, 0]", "num = [1, 1, 1, 0]"), "translational.x"),  # one zero at s = 0: position drifts
        (("[rotational.yaw]\nnum = [1, 0, 0]", "[rotational.yaw]\nnum = [1, 1, 1]"), "rotational.yaw"),
        (("rate_limit_deg_s = 2.0", "rate_limit_deg_s = -2.0"), "tilt.pitch.rate_limit_deg_s"),
        (("[translational.y]\nomega_n = 2.0\n", "[translational.y]\n"), "translational.y.omega_n"),
        (('name = "t"', 'name = "t"\n[input]\nspecific_force_gain = [1, 2]'), "input.specific_force_gain"),
        (("num = [1, 0, 0, 0]", "num = [1, 0, 0, 0, 0, 0]"), "translational.x"),  # improper
    ],
)
def test_bad_files_name_the_field(tmp_path, edit, field):
    old, new = edit
    text = BASE.replace(old, new, 1)
    assert text != BASE
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        w.load_washout(write(tmp_path, text))


def test_missing_channel_and_unknown_preset(tmp_path):
    text = BASE[: BASE.index("[rotational.roll]")]
    with pytest.raises(ConfigError, match="rotational"):
        w.load_washout(write(tmp_path, text))
    with pytest.raises(ConfigError, match="paper-000"):
        w.load_washout("no-such-washout")


@pytest.mark.parametrize(
    "edit, error",
    [
        # Negative scales and limits, and numbers out of their physical range.
        (
            ('name = "t"', 'name = "t"\n[input]\nspecific_force_gain = [0.5, -0.5, 1]'),
            r"input\.specific_force_gain\.1: must be between 0 and 2 \(.*\), got -0\.5",
        ),
        (('name = "t"', 'name = "t"\n[input]\nangular_velocity_gain = -1'), r"input\.angular_velocity_gain"),
        (('name = "t"', 'name = "t"\n[input]\nspecific_force_limit = [4, 4, 0]'), r"input\.specific_force_limit\.2"),
        (
            ('name = "t"', 'name = "t"\n[input]\nangular_velocity_limit_deg_s = [30, -30, 30]'),
            r"input\.angular_velocity_limit_deg_s\.1",
        ),
        (
            ("rate_limit_deg_s = 2.0", "rate_limit_deg_s = 45.0"),
            r"tilt\.pitch\.rate_limit_deg_s: must be greater than 0 and at most 30 deg/s \(.*\), got 45",
        ),
        (("[rotational.pitch]\nomega_b = 0.5", "[rotational.pitch]\nomega_b = 500.0"), r"rotational\.pitch\.omega_b"),
        (
            ("[translational.y]\nomega_n = 2.0\nzeta = 1.0", "[translational.y]\nomega_n = 2.0\nzeta = -1.0"),
            r"translational\.y\.zeta",
        ),
        (('name = "t"', 'name = "t"\ngravity = 0'), r"gravity"),
        # Strict types: no bool or string taken for a number; unknown fields are errors.
        (
            ('name = "t"', 'name = "t"\n[input]\nspecific_force_gain = true'),
            r"input\.specific_force_gain: must be 3 numbers",
        ),
        (('name = "t"', 'name = "t"\ngravity = "9.81"'), r"gravity: must be a number"),
        (
            ("[translational.y]\nomega_n = 2.0", "[translational.y]\nomega_n = true"),
            r"translational\.y\.omega_n: must be a number",
        ),
        (("num = [1.0404]", 'num = ["1.0404"]'), r"tilt\.pitch\.num\.0: must be a number"),
        (
            ("[translational.z]\nenabled = false", '[translational.z]\nenabled = "no"'),
            r"translational\.z\.enabled: must be true or false",
        ),
        (('name = "t"', 'name = "t"\ncolour = "red"'), r"colour: unknown field"),
        (
            ("[rotational.pitch]\nomega_b = 0.5", "[rotational.pitch]\nomega_b = 0.5\nrate_limit_deg_s = 3.0"),
            r"rotational\.pitch\.rate_limit_deg_s: unknown field",
        ),
        (
            ("[tilt.roll]\nomega_n = 1.0", "[tilt.roll]\nomega_b = 1.0\nomega_n = 1.0"),
            r"tilt\.roll\.omega_b: unknown field",
        ),
        (("den = [[1, 8.68, 9.61], [1, 0.2]]", "den = [[1, 8.68, 9.61], [0, 0]]"), r"translational\.x\.den: .*zero"),
    ],
)
def test_bad_values_name_the_field(tmp_path, edit, error):
    old, new = edit
    text = BASE.replace(old, new, 1)
    assert text != BASE
    with pytest.raises(ConfigError, match=r"w\.toml: " + error):
        w.load_washout(write(tmp_path, text))


def test_disabled_axes_keep_their_parameters_and_tilt_rate(tmp_path):
    disabled = "[tilt.roll]\nenabled = false\nomega_n = 1.0\nzeta = 1.0\nrate_limit_deg_s = 1.5"
    text = BASE.replace("[tilt.roll]\nomega_n = 1.0\nzeta = 1.0", disabled)
    m = w.load_washout(write(tmp_path, text))
    assert m.tilt[0].is_zero and m.tilt_rate_limit[0] == math.radians(1.5)
    assert m.translational[2].is_zero


def test_scalar_input_stands_for_all_axes_and_limits_convert_to_radians(tmp_path):
    inputs = "[input]\nspecific_force_gain = 0.5\nangular_velocity_limit_deg_s = 30"
    text = BASE.replace('name = "t"', 'name = "t"\n' + inputs)
    m = w.load_washout(write(tmp_path, text))
    assert m.specific_force_gain == (0.5, 0.5, 0.5)
    assert m.angular_velocity_limit == (30 * math.pi / 180.0,) * 3
    assert m.specific_force_limit == (math.inf,) * 3
    assert m.tilt_rate_limit[0] == w.DEFAULT_TILT_RATE_LIMIT


def test_negative_gain_rejected_from_python_too():
    with pytest.raises(ConfigError, match=r"specific_force_gain\[1\]: must not be negative"):
        w.ClassicalWashout("t", (OFF,) * 3, (OFF,) * 2, (OFF,) * 3, specific_force_gain=(1.0, -1.0, 1.0))


def test_kernel_parameter_slots_hold_the_model(paper):
    model = w.load_washout("hexapod-typical")
    par = model.discrete(DT).par
    assert par.shape == (w._N_PAR,)
    assert tuple(par[[w._K_FX, w._K_FY, w._K_FZ]]) == model.specific_force_gain
    assert tuple(par[[w._L_FX, w._L_FY, w._L_FZ]]) == model.specific_force_limit
    assert tuple(par[[w._K_P, w._K_Q, w._K_R]]) == model.angular_velocity_gain
    assert tuple(par[[w._L_P, w._L_Q, w._L_R]]) == model.angular_velocity_limit
    assert tuple(par[[w._TILT_ROLL, w._TILT_PITCH]]) == model.tilt_rate_limit
    assert (par[w._G], par[w._DT]) == (model.gravity, DT)


def test_translational_filter_with_one_zero_is_rejected():
    with pytest.raises(ConfigError, match="translational.x"):
        only(translational=(ContinuousFilter((1, 0), (1, 1)), OFF, OFF))


def test_non_uniform_time_is_a_data_error(paper):
    t = np.array([0.0, 0.01, 0.02, 0.035, 0.045])
    with pytest.raises(DataError, match="sample 3"):
        w.run(paper, motion(t))


def test_angular_acceleration_of_large_rotations(paper):
    """ε = dω/dt including the Coriolis-like terms of the Euler sequence (large, fast rotations, no tilt)."""
    n = 3000
    t = np.arange(n) * DT
    om = np.column_stack([0.6 * np.sin(1.3 * t), 0.5 * np.sin(1.7 * t + 1.0), 0.7 * np.sin(1.1 * t + 2.0)])
    pm = w.run(paper, motion(t, omega=om))
    assert np.abs(pm.pose[:, 3:]).max() > 0.2
    d_omega = (pm.angular_velocity[2:] - pm.angular_velocity[:-2]) / (2 * DT)
    err = np.abs(d_omega - pm.angular_acceleration[1:-1])
    assert err.max() <= 2e-3 * np.abs(pm.angular_acceleration).max()


def test_simulator_cue_at_an_offset_reference_point():
    """Yawing at a constant rate Ω, a pilot 1 m ahead of the centre feels the centripetal −Ω² forward."""
    n, Om = 50, 0.5
    t = np.arange(n) * DT
    pose = np.zeros((n, 6))
    pose[:, 5] = Om * t
    omega = np.tile([0.0, 0.0, Om], (n, 1))
    pm = w.PlatformMotion(t, pose, np.zeros((n, 3)), omega, np.zeros((n, 3)), np.zeros((n, 3)))
    cue = at_reference_point(w.simulator_cue(pm), [1.0, 0.0, 0.0])
    np.testing.assert_allclose(cue.specific_force, np.tile([-(Om**2), 0.0, -G], (n, 1)), atol=1e-12)
    np.testing.assert_allclose(cue.angular_velocity, omega, atol=1e-15)
