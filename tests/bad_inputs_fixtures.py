"""Bad inputs for :mod:`test_bad_inputs`: logs, rig and washout TOMLs, identify records, run directories.

:func:`make_fixtures` writes them all into one directory (a few hundred kB, well under a second).  The files
are written here byte by byte (numpy and the standard library, no motionbase writer), so a change to a reader
cannot change what it is tested on.  Names follow the reliability review (``../shared/reviews/
reliability-review.md`` §1); its case ids are in :mod:`test_bad_inputs`.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

__all__ = ["LOG_COLUMNS", "RATE_HZ", "make_fixtures", "write_log"]

#: Columns of a vehicle-motion log in SI units (README "Vehicle-motion sources").
LOG_COLUMNS = ("t", "f_x", "f_y", "f_z", "p", "q", "r", "roll", "pitch", "yaw")
#: Sample rate of the fixture logs, Hz; :data:`SECONDS` of flight each (small: every case runs in well under 1 s).
RATE_HZ = 100.0
SECONDS = 3.0
G = 9.80665


def flight(seconds: float = SECONDS, rate_hz: float = RATE_HZ) -> dict[str, np.ndarray]:
    """A gentle manoeuvre (a surge pulse, a roll-rate sine, the attitude it integrates to), SI units."""
    t = np.arange(0.0, seconds, 1.0 / rate_hz)
    p = 0.1 * np.sin(2 * np.pi * 0.4 * t)
    q = 0.02 * np.sin(2 * np.pi * 0.25 * t)
    roll = np.concatenate([[0.0], np.cumsum(p[1:] * np.diff(t))])
    pitch = 0.02 + np.concatenate([[0.0], np.cumsum(q[1:] * np.diff(t))])
    return {
        "t": t,
        "f_x": 2.0 * np.sin(2 * np.pi * 0.3 * t),
        "f_y": G * np.sin(roll) * 0.1,
        "f_z": -G * np.cos(roll) * np.cos(pitch),
        "p": p,
        "q": q,
        "r": np.zeros_like(t),
        "roll": roll,
        "pitch": pitch,
        "yaw": 0.3 + 0.0 * t,
    }


def write_log(path: Path, columns: dict[str, np.ndarray], *, header: list[str] | None = None, sep: str = ",") -> Path:
    """A CSV log of ``columns`` (``header`` overrides the names), numbers in ``repr`` form."""
    names = header or list(columns)
    rows = [sep.join(names)]
    values = list(columns.values())
    for i in range(len(values[0])):
        rows.append(sep.join(_cell(v[i]) for v in values))
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    return path


def _cell(x) -> str:
    if isinstance(x, str):
        return x
    x = float(x)
    return "" if np.isnan(x) else repr(x)


def _logs(root: Path) -> None:
    base = flight()
    n = len(base["t"])
    write_log(root / "good.csv", base)
    write_log(root / "missing_fz.csv", {k: v for k, v in base.items() if k != "f_z"})
    nan = dict(base, f_x=base["f_x"].copy())
    nan["f_x"][100] = np.nan
    write_log(root / "nan_cell.csv", nan)
    inf = dict(base, f_y=base["f_y"].copy())
    inf["f_y"][150] = np.inf
    write_log(root / "inf_cell.csv", inf)
    back = dict(base, t=base["t"].copy())
    back["t"][120] = 1.0
    write_log(root / "nonmono_time.csv", back)
    dup = dict(base, t=base["t"].copy())
    dup["t"][121] = dup["t"][120]
    write_log(root / "dup_time.csv", dup)
    write_log(root / "single_row.csv", {k: v[:1] for k, v in base.items()})
    write_log(root / "two_rows.csv", {k: v[:2] for k, v in base.items()})
    (root / "empty.csv").write_bytes(b"")
    (root / "header_only.csv").write_text(",".join(LOG_COLUMNS) + "\n")
    (root / "garbage.csv").write_bytes(bytes(range(0x80, 0x100)) * 8)
    (root / "adir.csv").mkdir()
    write_log(root / "wrong_ext.txt", base)
    # Degrees in radian columns: roll alone passes the plausibility bounds (the units check warns);
    # a pitch of 2-3 degrees as radians is beyond ±π/2 (an error naming the column).
    write_log(root / "deg_small.csv", dict(base, roll=np.degrees(base["roll"])))
    write_log(root / "deg_large.csv", dict(base, roll=np.degrees(base["roll"]), pitch=np.degrees(base["pitch"]) + 2))
    write_log(root / "g_units.csv", dict(base, f_x=base["f_x"] / G, f_y=base["f_y"] / G, f_z=base["f_z"] / G))
    write_log(root / "both_units.csv", dict(base, roll_deg=np.degrees(base["roll"])))
    write_log(root / "partial_pdot.csv", dict(base, p_dot=np.gradient(base["p"], base["t"])))
    text = {k: v.astype(object) for k, v in base.items()}
    text["f_x"][42] = "abc"
    write_log(root / "text_cell.csv", text)
    write_log(root / "dup_header.csv", base, header=["t", "f_x", "f_x", "f_z", "p", "q", "r", "roll", "pitch", "yaw"])
    write_log(root / "fx1e30.csv", dict(base, f_x=np.full(n, 1e30)))
    write_log(root / "fx1e30_one_row.csv", dict(base, f_x=np.where(np.arange(n) == 77, 1e30, base["f_x"])))
    write_log(root / "p1e6.csv", dict(base, p=np.full(n, 1e6)))
    write_log(root / "q25.csv", dict(base, q=np.where(np.arange(n) == 50, 25.0, base["q"])))
    write_log(root / "pitch2.csv", dict(base, pitch=np.full(n, 2.0)))
    write_log(root / "pdot_huge.csv", dict(base, p_dot=np.full(n, 1e4), q_dot=np.zeros(n), r_dot=np.zeros(n)))
    write_log(root / "t_huge.csv", dict(base, t=base["t"] + 1e11))
    gap = dict(base, t=np.where(np.arange(n) >= 150, base["t"] + 3600.0, base["t"]))
    write_log(root / "gap.csv", gap)
    write_log(root / "gap_0p6.csv", dict(base, t=np.where(np.arange(n) >= 150, base["t"] + 0.6, base["t"])))
    write_log(root / "t_tiny.csv", dict(base, t=base["t"] * 1e-6))  # dt 1e-8 s: "5 µs of flight"
    write_log(root / "ms.csv", dict(base, t=base["t"] * 1e3))
    write_log(root / "us.csv", dict(base, t=base["t"] * 1e6))
    write_log(root / "semicolon.csv", base, sep=";")
    (root / "bom.csv").write_bytes(b"\xef\xbb\xbf" + (root / "good.csv").read_bytes())
    latin = (root / "good.csv").read_bytes().replace(b"roll", b"r\xe9ll", 1)
    (root / "latin1.csv").write_bytes(latin)
    write_log(root / "negative_t.csv", dict(base, t=base["t"] - base["t"][-1]))
    _parquet_logs(root, base)


def _parquet_logs(root: Path, base: dict[str, np.ndarray]) -> None:
    import pandas as pd

    frame = pd.DataFrame(base)
    frame.to_parquet(root / "good.parquet", index=False)
    frame.drop(columns=["r"]).to_parquet(root / "missing_r.parquet", index=False)
    bad = frame.copy()
    bad.loc[10, "q"] = np.nan
    bad.to_parquet(root / "nan.parquet", index=False)
    bad.loc[10, "q"] = np.inf
    bad.to_parquet(root / "inf.parquet", index=False)
    frame.astype({"f_x": str}).to_parquet(root / "str_col.parquet", index=False)
    frame.assign(f_x=frame["f_x"] > 0).to_parquet(root / "bool_col.parquet", index=False)
    frame.assign(t=np.where(np.arange(len(frame)) == 120, 0.5, frame["t"])).to_parquet(
        root / "nonmono.parquet", index=False
    )
    frame.iloc[:0].to_parquet(root / "zero_rows.parquet", index=False)
    frame.assign(t=pd.to_datetime(frame["t"], unit="s")).to_parquet(root / "datetime_t.parquet", index=False)
    frame.assign(f_x=1e30).to_parquet(root / "fx1e30.parquet", index=False)
    (root / "empty.parquet").write_bytes(b"")
    (root / "garbage.parquet").write_bytes(bytes(range(256)) * 4)
    whole = (root / "good.parquet").read_bytes()
    (root / "truncated.parquet").write_bytes(whole[: len(whole) // 2])


# ----------------------------------------------------------------------------- rig and washout descriptions

ELECTRIC = """kind = "stewart"
name = "fixture-6dof"
description = "the electric-6dof preset, as a file"
source = "motionbase/presets/rigs/electric-6dof.toml"
reference_point = [0.5, 0.0, -1.2]

[geometry]
platform_radius = 0.9
base_radius = 1.3
platform_joint_angle_deg = 20.0
base_joint_angle_deg = 20.0
neutral_height = 1.4

[actuators]
min_length = 1.333
max_length = 1.933
max_velocity = 0.6
max_acceleration = 10.0
max_force = 15000.0

[platform]
mass = 800.0
inertia = [500.0, 500.0, 900.0]
centre_of_mass = [0.0, 0.0, -0.3]

[payload]
mass = 1000.0
inertia = [700.0, 900.0, 900.0]
centre_of_mass = [0.2, 0.0, -1.0]
"""

#: Rig files: name -> (text of the electric rig with these line replacements).
RIG_CHANGES: dict[str, dict[str, str]] = {
    "rig_wrong_type": {"platform_radius = 0.9": 'platform_radius = "big"'},
    "rig_negative_len": {"min_length = 1.333": "min_length = -1.333"},
    "rig_missing_key": {"max_velocity = 0.6\n": ""},
    "rig_unknown_key": {"neutral_height = 1.4": "neutral_height = 1.4\nfoo = 1.0"},
    "rig_typo": {"max_velocity = 0.6": "max_velocty = 0.6"},
    "rig_typo_table": {"[payload]": "[paylod]"},
    "rig_typo_top": {'name = "fixture-6dof"': 'nmae = "fixture-6dof"'},
    "rig_min_gt_max": {"min_length = 1.333": "min_length = 2.5"},
    "rig_neutral_outside": {"neutral_height = 1.4": "neutral_height = 3.0"},
    "rig_nan": {"max_velocity = 0.6": "max_velocity = nan"},
    "rig_inf": {"max_acceleration = 10.0": "max_acceleration = inf"},
    "rig_huge": {"max_velocity = 0.6": "max_velocity = 1e300", "max_acceleration = 10.0": "max_acceleration = 1e300"},
    "rig_huge_acc": {"max_acceleration = 10.0": "max_acceleration = 1e300"},
    "rig_tiny": {"max_velocity = 0.6": "max_velocity = 1e-12"},
    "rig_tiny_acc": {"max_acceleration = 10.0": "max_acceleration = 1e-12"},
    "rig_list5": {"max_velocity = 0.6": "max_velocity = [0.6, 0.6, 0.6, 0.6, 0.6]"},
    "rig_list6": {"max_velocity = 0.6": "max_velocity = [0.6, 0.6, 0.6, 0.6, 0.6, 0.5]"},
    "rig_kind_bad": {'kind = "stewart"': 'kind = "delta"'},
    "rig_kind_missing": {'kind = "stewart"\n': ""},
    "rig_angle_0": {"platform_joint_angle_deg = 20.0": "platform_joint_angle_deg = 0.0"},
    "rig_angle_119": {
        "_joint_angle_deg = 20.0\nbase": "_joint_angle_deg = 119.9\nbase",
        "deg = 20.0\nn": "deg = 119.9\nn",
    },
    "rig_huge_height": {"neutral_height = 1.4": "neutral_height = 1e200", "max_length = 1.933": "max_length = 1e201"},
    "rig_negative_mass": {"mass = 800.0": "mass = -800.0"},
    "rig_mass_true": {"mass = 800.0": "mass = true"},
    "rig_mass_huge": {"mass = 1000.0": "mass = 1e12"},
    "rig_inertia_negative": {"inertia = [500.0, 500.0, 900.0]": "inertia = [-500.0, 500.0, 900.0]"},
    "rig_inertia_two": {"inertia = [500.0, 500.0, 900.0]": "inertia = [500.0, 500.0]"},
    "rig_reference_two": {"reference_point = [0.5, 0.0, -1.2]": "reference_point = [0.5, 0.0]"},
    "rig_str": {"max_velocity = 0.6": 'max_velocity = "0.6"'},
    "rig_true": {"max_velocity = 0.6": "max_velocity = true"},
    "rig_force_negative": {"max_force = 15000.0": "max_force = -1.0"},
    "rig_radius_zero": {"platform_radius = 0.9": "platform_radius = 0.0"},
    "rig_radius_huge": {"base_radius = 1.3": "base_radius = 1e6"},
    "rig_height_negative": {"neutral_height = 1.4": "neutral_height = -1.4"},
}

ROTARY = """kind = "rotary"
name = "fixture-rotary"
description = "a rotary rig"
source = "tests"
centroid_height = 0.1

[roll]
min_angle_deg = -45.0
max_angle_deg = 45.0
max_rate_deg_s = 16.99
max_acceleration_deg_s2 = 60.0

[pitch]
min_angle_deg = -45.0
max_angle_deg = 45.0
max_rate_deg_s = 11.63
max_acceleration_deg_s2 = 60.0

[yaw]
min_angle_deg = -45.0
max_angle_deg = 45.0
max_rate_deg_s = 15.0
max_acceleration_deg_s2 = 60.0

[platform]
mass = 136.0
inertia = [40.0, 45.0, 30.0]
centre_of_mass = [0.0, 0.0, -0.1]
"""

ROTARY_CHANGES: dict[str, dict[str, str]] = {
    "rot_rate_zero": {"max_rate_deg_s = 16.99": "max_rate_deg_s = 0.0"},
    "rot_min_gt_max": {"min_angle_deg = -45.0": "min_angle_deg = 50.0"},  # the first: roll
    "rot_typo": {"max_rate_deg_s = 11.63": "max_rate_dg_s = 11.63"},
    "rot_rate_true": {"max_rate_deg_s = 15.0": "max_rate_deg_s = true"},
    "rot_rate_huge": {"max_rate_deg_s = 15.0": "max_rate_deg_s = 1e300"},
}

WASHOUT = """name = "fixture-washout"
description = "paper-000, as a file"
source = "motionbase/presets/washout/paper-000.toml"

[input]
specific_force_gain = [0.7, 0.7, 0.7]
angular_velocity_gain = [1.0, 1.0, 1.0]

[translational.x]
num = [[1.0, 0.0, 0.0], [1.0, 0.0]]
den = [[1.0, 8.68, 9.61], [1.0, 0.2]]

[translational.y]
num = [[1.0, 0.0, 0.0], [1.0, 0.0]]
den = [[1.0, 8.68, 9.61], [1.0, 0.2]]

[translational.z]
num = [[1.0, 0.0, 0.0], [1.0, 0.0]]
den = [[1.0, 8.68, 9.61], [1.0, 0.2]]

[tilt.roll]
num = [1.0404]
den = [1.0, 2.04, 1.0404]
rate_limit_deg_s = 3.0

[tilt.pitch]
num = [1.0404]
den = [1.0, 2.04, 1.0404]
rate_limit_deg_s = 3.0

[rotational.roll]
num = [1.0, 0.0, 0.0]
den = [1.0, 2.04, 1.0404]

[rotational.pitch]
num = [1.0, 0.0, 0.0]
den = [1.0, 2.04, 1.0404]

[rotational.yaw]
num = [1.0, 0.0, 0.0]
den = [1.0, 2.04, 1.0404]
"""

WASHOUT_CHANGES: dict[str, dict[str, str]] = {
    "wo_unstable": {"2.04, 1.0404]\nrate_limit": "-2.04, 1.0404]\nrate_limit"},  # the first: tilt.roll
    "wo_unknown_key": {"angular_velocity_gain = [1.0, 1.0, 1.0]": "angular_velocity_gain = [1.0, 1.0, 1.0]\nbogus = 1"},
    "wo_typo": {"specific_force_gain = [0.7, 0.7, 0.7]": "specific_force_gian = [0.7, 0.7, 0.7]"},
    "wo_missing_table": {"[rotational.yaw]\nnum = [1.0, 0.0, 0.0]\nden = [1.0, 2.04, 1.0404]\n": ""},
    "wo_wrong_type": {"specific_force_gain = [0.7, 0.7, 0.7]": 'specific_force_gain = "x"'},
    "wo_nan_gain": {"specific_force_gain = [0.7, 0.7, 0.7]": "specific_force_gain = [nan, 0.7, 0.7]"},
    "wo_gain_1e6": {"specific_force_gain = [0.7, 0.7, 0.7]": "specific_force_gain = [1e6, 1e6, 1e6]"},
    "wo_gain_true": {"specific_force_gain = [0.7, 0.7, 0.7]": "specific_force_gain = [true, 0.7, 0.7]"},
    "wo_gain_str": {"specific_force_gain = [0.7, 0.7, 0.7]": 'specific_force_gain = ["0.7", 0.7, 0.7]'},
    "wo_zero_den": {"0.0]\nden = [1.0, 2.04, 1.0404]": "0.0]\nden = [0.0]"},  # the first: rotational.roll
    "wo_negative_ratelimit": {"rate_limit_deg_s = 3.0\n\n[tilt.pitch]": "rate_limit_deg_s = -3.0\n\n[tilt.pitch]"},
    "wo_ratelimit_huge": {"rate_limit_deg_s = 3.0\n\n[tilt.pitch]": "rate_limit_deg_s = 1e9\n\n[tilt.pitch]"},
    "wo_angular_gain_1e6": {"angular_velocity_gain = [1.0, 1.0, 1.0]": "angular_velocity_gain = [1e6, 1.0, 1.0]"},
}


def _descriptions(root: Path) -> None:
    for name, text in (("rig_good", ELECTRIC), ("rot_good", ROTARY), ("wo_good", WASHOUT)):
        (root / f"{name}.toml").write_text(text)
    for base, changes in ((ELECTRIC, RIG_CHANGES), (ROTARY, ROTARY_CHANGES), (WASHOUT, WASHOUT_CHANGES)):
        for name, edits in changes.items():
            text = base
            for old, new in edits.items():
                assert old in text, (name, old)
                text = text.replace(old, new, 1)
            (root / f"{name}.toml").write_text(text)
    (root / "rig_empty.toml").write_bytes(b"")
    (root / "rig_garbage.toml").write_bytes(b"\x00\xa4\xff" * 64)
    (root / "rig_bad_toml.toml").write_text(ELECTRIC.replace("[actuators]", "[actuators"))
    (root / "rig_latin1.toml").write_bytes(("# Géométrie\n" + ELECTRIC).encode("latin-1"))
    (root / "rigdir.toml").mkdir()
    _explicit_rigs(root)


def _explicit_rigs(root: Path) -> None:
    """Joints given explicitly: two that coincide, and vertical legs (a singular Jacobian)."""
    angles = np.radians([0, 20, 120, 140, 240, 260])
    base = np.stack([1.3 * np.cos(angles), 1.3 * np.sin(angles), np.zeros(6)], axis=1)
    coincide = base.copy()
    coincide[1] = coincide[0]
    head = ELECTRIC.split("[geometry]")[0]
    tail = "[actuators]" + ELECTRIC.split("[actuators]")[1]
    for name, b, p in (("rig_coincide", coincide, base * 0.7), ("rig_planar_singular", base, base)):
        geometry = f"[geometry]\nbase_joints = {b.tolist()}\nplatform_joints = {p.tolist()}\nneutral_height = 1.6\n\n"
        (root / f"{name}.toml").write_text(head + geometry + tail)


# ----------------------------------------------------------------------------- identify records


def _identify(root: Path) -> None:
    rng = np.random.default_rng(15)
    n = 1000
    u = np.sign(rng.standard_normal(n))
    y = np.zeros(n)
    for k in range(2, n):
        y[k] = 1.5 * y[k - 1] - 0.7 * y[k - 2] + 0.5 * u[k - 1] + 0.01 * rng.standard_normal()
    t = np.arange(n) * 0.01

    def write(name: str, cols: dict) -> None:
        write_log(root / name, cols)

    good = {"time": t, "input": u, "output": y}
    write("id_good.csv", good)
    write("id_missing_output.csv", {"time": t, "input": u})
    write("id_gap.csv", dict(good, time=np.where(np.arange(n) >= 500, t + 0.5, t)))
    write("id_single.csv", {k: v[:1] for k, v in good.items()})
    u_nan = u.copy()
    u_nan[7] = np.nan
    write("id_nan.csv", dict(good, input=u_nan))
    write("id_const.csv", dict(good, input=np.ones(n)))
    (root / "id_garbage.csv").write_bytes(b"\xf2\x81" * 100)
    (root / "id_empty.csv").write_bytes(b"")
    write("id_other_ts.csv", dict(good, time=np.arange(n) * 0.02))
    t_dup = t.copy()
    t_dup[10] = t_dup[9]
    write("id_dup_time.csv", dict(good, time=t_dup))
    write("id_5rows.csv", {k: v[:5] for k, v in good.items()})
    write("id_huge.csv", dict(good, output=y * 1e300))
    write("id_text.csv", dict(good, output=np.where(np.arange(n) == 3, np.nan, y)))


# ----------------------------------------------------------------------------- run directories for report


def _run_dirs(root: Path) -> None:
    (root / "empty_run").mkdir()
    garbage = root / "garbage_run"
    garbage.mkdir()
    (garbage / "summary.json").write_bytes(b"\xe7\x00\xff" * 20)
    brace = root / "brace_run"
    brace.mkdir()
    (brace / "summary.json").write_text('{"kind": "cue", ')
    listrun = root / "list_run"
    listrun.mkdir()
    (listrun / "summary.json").write_text(json.dumps([1, 2, 3]))
    # A drive log cut by SIGKILL: the header and rows, mid-motion, no end marker and no stats.json.
    killed = root / "killed_drive"
    killed.mkdir()
    t = np.arange(0.0, 2.0, 0.002)
    lengths = 1.633 + 0.05 * np.sin(2 * np.pi * 0.5 * t)[:, None] * np.ones(6)
    rows = ["t," + ",".join(f"length_{j}" for j in range(1, 7))]
    rows += [f"{float(ti)!r}," + ",".join(repr(float(v)) for v in row) for ti, row in zip(t, lengths)]
    header = "# motionbase drive log; run_id=0f1e2d3c4b5a69788796a5b4c3d2e1f0; started_utc=2026-12-16T12:00:00+00:00"
    (killed / "drive.csv").write_text("\n".join([header, *rows]) + "\n")
    legacy = root / "killed_drive_legacy"  # a log from before the header and end marker: just as incomplete
    legacy.mkdir()
    (legacy / "drive.csv").write_text("\n".join(rows) + "\n")


def make_fixtures(root: Path) -> Path:
    """Write every fixture into ``root`` (created); returns ``root``."""
    root.mkdir(parents=True, exist_ok=True)
    _logs(root)
    _descriptions(root)
    _identify(root)
    _run_dirs(root)
    return root
