"""Log checks: plausibility bounds per column, gaps in time (across chunks too), unit warnings."""

import math

import numpy as np
import pytest

from motionbase.cli.app import flag_words
from motionbase.errors import ConfigError, DataError
from motionbase.live.telemetry import plausibility
from motionbase.motion import STANDARD_GRAVITY as G
from motionbase.vehicle import load_vehicle_motion
from motionbase.vehicle.jsbsim_flight import list_scenarios
from motionbase.vehicle.log_checks import DEFAULT_MAX_GAP_S, LogChecks, check_chunk, units_warnings

FORCE, RATES, RATE_RATES, ATTITUDE = (
    ("f_x", "f_y", "f_z"),
    ("p", "q", "r"),
    ("p_dot", "q_dot", "r_dot"),
    (
        "roll",
        "pitch",
        "yaw",
    ),
)


def columns_of(motion) -> dict[str, np.ndarray]:
    """The log columns (SI) of a VehicleMotion, as the reader hands them over."""
    out = {"t": np.array(motion.t)}
    for names, values in (
        (FORCE, motion.specific_force),
        (RATES, motion.angular_velocity),
        (RATE_RATES, motion.angular_acceleration),
        (ATTITUDE, motion.attitude),
    ):
        for i, name in enumerate(names):
            out[name] = np.array(values[:, i])
    return out


@pytest.fixture(scope="module")
def flights() -> dict[str, dict[str, np.ndarray]]:
    return {name: columns_of(load_vehicle_motion(f"jsbsim:{name}")) for name in list_scenarios()}


def level(n: int = 20, dt: float = 0.01) -> dict[str, np.ndarray]:
    t = np.arange(n) * dt
    cols = {name: np.zeros(n) for name in FORCE + RATES + RATE_RATES + ATTITUDE}
    cols["t"], cols["f_z"] = t, np.full(n, -G)
    return cols


def check(cols, checks=LogChecks(), row_offset=0, line_offset=2, previous_t=None, first_t=None):
    check_chunk(
        cols,
        source="log.csv",
        row_offset=row_offset,
        line_offset=line_offset,
        checks=checks,
        previous_t=previous_t,
        first_t=first_t,
    )


# ----------------------------------------------------------------------------- plausibility


@pytest.mark.parametrize(
    "column, value, shown",
    [
        ("f_x", 1e30, "1e+30 m/s² is beyond the plausible ±294 m/s² (30 g)"),
        ("f_y", -300.0, "-300 m/s²"),
        ("f_z", 295.0, "295 m/s²"),
        ("p", 1e6, "1e+06 rad/s is beyond the plausible ±20 rad/s (1146 °/s)"),
        ("q", -20.5, "-20.5 rad/s"),
        ("r", 21.0, "21 rad/s"),
        ("p_dot", 201.0, "201 rad/s² is beyond the plausible ±200 rad/s²"),
        ("q_dot", -1e4, "-10000 rad/s²"),
        ("r_dot", 300.0, "300 rad/s²"),
        ("pitch", 2.0, "2 rad is beyond the plausible ±π/2 rad (a Z-Y-X Euler pitch) of a flight log; a column in deg"),
        ("roll", 2e6, "2e+06 rad is beyond the plausible ±1e+06 rad (160,000 turns)"),
        ("yaw", -2e6, "-2e+06 rad"),
    ],
)
def test_each_bound_is_refused_naming_column_row_and_line(column, value, shown):
    cols = level()
    cols[column][7] = value
    with pytest.raises(DataError) as info:
        check(cols, row_offset=1000)
    message = str(info.value)
    assert message.startswith(f"log.csv: column '{column}', row 1007 (line 1009): ")
    assert shown in message
    assert message.endswith("pass `allow_implausible` to accept it")
    assert "--allow-implausible to accept it" in flag_words(message)
    check(cols, checks=LogChecks(allow_implausible=True), row_offset=1000)  # accepted when asked


def test_bounds_are_inclusive_and_the_live_ones():
    cols = level()
    cols["f_x"][:] = 30 * G
    cols["p"][:] = -20.0
    cols["q_dot"][:] = 200.0
    cols["pitch"][:] = math.pi / 2 + 1e-3
    check(cols)
    # One copy of the numbers: the live telemetry check uses the same objects.
    assert plausibility.MAX_PLAUSIBLE_SPECIFIC_FORCE == 30 * G
    assert plausibility.MAX_PLAUSIBLE_RATE == 20.0


def test_time_bound_and_a_parquet_message_without_line():
    cols = level()
    cols["t"] = 2e10 + cols["t"]
    with pytest.raises(DataError, match=r"^log.csv: column 't', row 0: 2e\+10 s is beyond .*317 years"):
        check(cols, line_offset=None)


def test_missing_optional_columns_are_not_checked():
    cols = level()
    for name in RATE_RATES:
        del cols[name]
    check(cols)


# ----------------------------------------------------------------------------- gaps


def test_a_gap_is_an_error_naming_the_row_the_gap_and_where_to_start():
    cols = level(500)
    cols["t"] += 100.0
    cols["t"][250:] += 3600.0
    with pytest.raises(DataError) as info:
        check(cols, row_offset=0, first_t=100.0)
    message = str(info.value)
    assert message.startswith("log.csv: column 't', row 250 (line 252): a gap of 3600.01 s in time")
    assert "from 102.49 s to 3702.5 s (more than `max_gap_s` 0.5 s)" in message
    cli = flag_words(message)
    assert "use --start 3602.5 to begin after it, or a larger --max-gap" in cli  # from the first row
    assert "more than --max-gap 0.5 s" in cli
    with pytest.raises(DataError, match=r"use `start_s` \(t = 3702.5 s\) to begin after it"):
        check(cols)  # without the first time: the time after the gap
    check(cols, checks=LogChecks(max_gap_s=4000.0))
    check(cols, checks=LogChecks(max_gap_s=math.inf))


def test_a_gap_at_a_chunk_boundary_is_found_with_previous_t():
    cols = level(10)
    cols["t"] += 10.0
    check(cols, row_offset=100, previous_t=9.99)  # 10 ms: no gap
    with pytest.raises(DataError, match=r"column 't', row 100 \(line 102\): a gap of 1 s in time, from 9 s to 10 s"):
        check(cols, row_offset=100, previous_t=9.0)


def test_a_step_of_exactly_max_gap_is_accepted():
    cols = level(4, dt=DEFAULT_MAX_GAP_S)
    check(cols)
    check(cols, previous_t=-DEFAULT_MAX_GAP_S)


def test_every_step_a_gap_says_the_unit_is_wrong():
    cols = level(50)
    cols["t"] = cols["t"] * 1000.0  # ms
    with pytest.raises(DataError, match="median sample interval is 10 s .* milliseconds"):
        check(cols)


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, "1", True, None])
def test_bad_max_gap_is_a_config_error(bad):
    with pytest.raises(ConfigError, match=r"^max_gap_s: must be a positive number of seconds"):
        LogChecks(max_gap_s=bad)


def test_allow_implausible_must_be_a_bool():
    with pytest.raises(ConfigError, match="^allow_implausible:"):
        LogChecks(allow_implausible="yes")


# ----------------------------------------------------------------------------- real flights and units


def test_the_built_in_flights_pass_every_check_and_warn_of_nothing(flights):
    for name, cols in flights.items():
        check(cols)
        assert units_warnings(cols, source=name) == [], name


def scaled(cols, names, factor):
    out = dict(cols)
    for name in names:
        out[name] = cols[name] * factor
    return out


@pytest.mark.parametrize(
    "flight, change, expected",
    [
        ("b737-takeoff", lambda c: scaled(c, FORCE, 1 / G), "f_z rests at -1.00: the log looks like it is in g"),
        ("b737-landing", lambda c: scaled(c, FORCE, 1 / G), "in g, not m/s² (multiply by 9.80665)"),
        ("b737-turns", lambda c: scaled(c, FORCE, 1 / 0.3048), "looks like it is in ft/s²"),
        ("b737-yaw", lambda c: scaled(c, ("f_z",), -1.0), "f_z rests at +9.79: body z points down"),
        ("b737-turns", lambda c: scaled(c, ATTITUDE, 180 / math.pi), "attitude looks like it is in degrees"),
        ("b737-takeoff", lambda c: scaled(c, ATTITUDE, 180 / math.pi), "attitude looks like it is in degrees"),
        ("b737-yaw", lambda c: scaled(c, RATES, 180 / math.pi), "body rates look like they are in °/s"),
        ("b737-landing", lambda c: scaled(c, RATES, 180 / math.pi), "body rates look like they are in °/s"),
        (
            "b737-turns",
            lambda c: {**c, "yaw": np.degrees(c["yaw"]) % 360.0},
            "column 'yaw' jumps by 360 at row",
        ),
        ("b737-pitch", lambda c: scaled(c, ("t",), 1000.0), "time is in milliseconds or microseconds"),
        ("b737-pitch", lambda c: scaled(c, ("t",), 1e-6), "median sample interval is 1e-08 s"),
    ],
)
def test_each_units_warning_fires_on_a_scaled_real_flight(flights, flight, change, expected):
    real = flights[flight]
    assert units_warnings(real, source=flight) == []
    warnings = units_warnings(change(real), source=flight)
    assert len(warnings) == 1, warnings
    assert warnings[0].startswith(f"{flight}: ") and expected in warnings[0]
    assert "\n" not in warnings[0]


def test_a_log_that_rotates_with_a_constant_attitude_is_not_a_unit_mistake():
    cols = level(400)
    cols["r"][:] = 0.2  # synthetic: turning without the attitude following
    assert units_warnings(cols, source="x") == []


def test_short_or_partial_chunks_warn_of_nothing():
    assert units_warnings(level(2), source="x") == []
    assert units_warnings({"t": np.arange(10.0) * 0.01}, source="x") == []


def test_absurd_values_print_no_numpy_warning(recwarn):
    cols = level(50)
    for name in FORCE + RATES + ATTITUDE:
        cols[name][:] = np.linspace(-1e300, 1e300, 50)
    cols["t"] = np.concatenate([[-1.7e308], np.arange(48.0), [1.7e308]])  # its steps overflow
    units_warnings(cols, source="x")
    with pytest.raises(DataError, match="a gap of 1.7e"):
        check(cols, checks=LogChecks(allow_implausible=True, max_gap_s=1e300))
    assert [str(w.message) for w in recwarn if issubclass(w.category, RuntimeWarning)] == []
