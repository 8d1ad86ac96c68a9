"""The bad-input suite (issue 15 item 6): every command given what a new user might type, table-driven.

Each :class:`Case` is a command line (``{fx}``: the shared fixtures of :mod:`bad_inputs_fixtures`; ``{w}``: the
case's own working directory, where it runs) and what must come of it:

- the exit code: 0 done, 1 the answer is "no" (an unreachable pose), 2 a user error, 130 interrupted;
- on failure exactly one line ``error: ...`` on stderr (``warning: ...`` lines allowed where stated), and it
  names what the user typed (the option, field, column, file: :attr:`Case.names`), never a Python parameter
  name, pydantic's ``constrained-float`` or numpy's ``RuntimeWarning``; no traceback anywhere;
- whether a ``warning:`` line is expected (True), forbidden (False) or allowed (None);
- no file that existed before (fixtures, and the case's directory) changed (sha256), and a failed run leaves
  nothing new behind (a failed ``cue --out NEW`` leaves no NEW).

The cases run in this process (:func:`motionbase.cli.main` with ``argv``), each under a timer (a hang fails the
case); a few that only a real process shows (Ctrl-C during the imports, a real SIGINT) run as subprocesses.
Ids follow the reliability review (``../shared/reviews/reliability-review.md`` §1): R rig show, K ik/fk,
C cue, I identify, D drive, S stream, P report, T top level; ``X`` ids are cases added here.
"""

from __future__ import annotations

import hashlib
import os
import re
import shlex
import signal
import socket
import subprocess
import sys
import warnings
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from bad_inputs_fixtures import make_fixtures

#: A case that runs longer than this is a hang (the first cue or drive compiles numba kernels: tens of seconds).
CASE_TIMEOUT_S = 120


@dataclass(frozen=True)
class Case:
    """One command line and what must come of it (module docstring)."""

    id: str
    argv: tuple[str, ...]
    code: int
    names: tuple[str, ...] = ()
    warning: bool | None = False
    setup: Callable[[Path, Path], None] | None = None
    #: Files of the case's directory the command is asked to replace (``--force``).
    replaces: tuple[str, ...] = ()
    #: The case needs file permissions that bind its user (root reads and writes anything: skipped as root).
    unprivileged: bool = False

    @property
    def command(self) -> str:
        """The command's name for the tallies (``rig show``, ``cue``, ..., ``top level``)."""
        words = [a for a in self.argv if not a.startswith("-")]
        if self.id.lstrip("X-").startswith("T") or not words or words[0] not in COMMANDS:
            return "top level"
        return "rig show" if words[0] == "rig" else words[0]


COMMANDS = ("rig", "ik", "fk", "cue", "identify", "drive", "stream", "report", "rig-emulator", "tune")


def case(id: str, line: str, code: int, *names: str, warning=False, setup=None, replaces=(), unprivileged=False):
    return Case(id, tuple(shlex.split(line)), code, names, warning, setup, tuple(replaces), unprivileged)


# ----------------------------------------------------------------------------- setups (pre-existing files)


def _file(name: str, text: str = "precious\n") -> Callable[[Path, Path], None]:
    def setup(fx: Path, w: Path) -> None:
        (w / name).write_text(text)

    return setup


def _previous_run(name: str = "prev") -> Callable[[Path, Path], None]:
    """A directory holding a previous run's files (the bytes only matter: they must not change)."""

    def setup(fx: Path, w: Path) -> None:
        d = w / name
        d.mkdir()
        (d / "summary.json").write_text('{"kind": "cue", "duration_s": 55.0}\n')
        (d / "cue.csv").write_text("t,length_1\n0.0,1.633\n")
        (d / "report.html").write_text("<html>old flight</html>\n")

    return setup


def _file_in_dir(path: str) -> Callable[[Path, Path], None]:
    def setup(fx: Path, w: Path) -> None:
        (w / path).parent.mkdir(parents=True, exist_ok=True)
        (w / path).write_text("precious\n")

    return setup


def _unreadable(name: str, source: str = "good.csv") -> Callable[[Path, Path], None]:
    """A copy of a fixture that its owner cannot read (mode 000; root reads it anyway: such cases are skipped)."""

    def setup(fx: Path, w: Path) -> None:
        (w / name).write_bytes((fx / source).read_bytes())
        (w / name).chmod(0)

    return setup


def _read_only_dir(name: str = "ro_dir", *also) -> Callable[[Path, Path], None]:
    def setup(fx: Path, w: Path) -> None:
        for extra in also:
            extra(fx, w)
        (w / name).mkdir()
        (w / name).chmod(0o555)

    return setup


#: Sockets a setup holds open for its case (closed after it).
_HELD: list[socket.socket] = []


def _port_in_use(port: int) -> Callable[[Path, Path], None]:
    def setup(fx: Path, w: Path) -> None:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            sock.bind(("127.0.0.1", port))
        except OSError:  # in use already: by something else, which serves the case as well
            sock.close()
            return
        _HELD.append(sock)

    return setup


def _a_dir(name: str) -> Callable[[Path, Path], None]:
    def setup(fx: Path, w: Path) -> None:
        (w / name).mkdir()
        (w / name / "keep.txt").write_text("keep\n")

    return setup


# ----------------------------------------------------------------------------- the table

LOG = "{fx}/good.csv"
CUE = "cue --no-report --out {w}/run"  # + --vehicle ...
DRIVE = "drive --source replay:{fx}/good.csv --duration 0.3"
#: A frame template that sends all six actuators (so that only the option under test is wrong).
SIX = "".join(f"<Axis{j}a>" for j in range(1, 7))
STREAM = "stream --vehicle {fx}/good.csv --to 127.0.0.1:9 --speed 100"

RIG_SHOW = [
    case("R01", "rig show no-such-rig", 2, "no-such-rig"),
    case("R02", "rig show /nonexistent/rig.toml", 2, "/nonexistent/rig.toml"),
    case("R03", "rig show {fx}/rigdir.toml", 2, "rigdir.toml"),
    case("R04", "rig show {fx}/rig_empty.toml", 2, "kind"),
    case("R05", "rig show {fx}/rig_garbage.toml", 2, "rig_garbage.toml"),
    case("R06", "rig show {fx}/rig_bad_toml.toml", 2, "invalid TOML"),
    case("R07", "rig show {fx}/rig_wrong_type.toml", 2, "geometry.platform_radius"),
    case("R08", "rig show {fx}/rig_negative_len.toml", 2, "actuators.min_length"),
    case("R09", "rig show {fx}/rig_missing_key.toml", 2, "actuators.max_velocity"),
    case("R10", "rig show {fx}/rig_unknown_key.toml", 2, "geometry.foo"),
    case("R11", "rig show {fx}/rig_min_gt_max.toml", 2, "actuators.min_length"),
    case("R12", "rig show {fx}/rig_neutral_outside.toml", 2, "geometry.neutral_height"),
    case("R13", "rig show {fx}/rig_nan.toml", 2, "actuators.max_velocity"),
    case("R14", "rig show {fx}/rig_inf.toml", 2, "actuators.max_acceleration"),
    case("R15", "rig show {fx}/rig_huge.toml", 2, "actuators.max_velocity"),
    case("R16", "rig show {fx}/rig_tiny.toml", 2, "actuators.max_velocity"),
    case("R17", "rig show {fx}/rig_list5.toml", 2, "actuators.max_velocity"),
    case("R18", "rig show {fx}/rig_kind_bad.toml", 2, "kind", "delta"),
    case("R19", "rig show {fx}/rig_kind_missing.toml", 2, "kind"),
    case("R20", "rig show {fx}/rig_angle_0.toml", 2, "geometry.platform_joint_angle_deg"),
    case("R21", "rig show {fx}/rig_angle_119.toml", 0),
    case("R22", "rig show {fx}/rig_huge_height.toml", 2, "geometry"),
    case("R23", "rig show {fx}/rig_negative_mass.toml", 2, "platform.mass"),
    case("R24", "rig show {fx}/rig_str.toml", 2, "actuators.max_velocity"),
    case("R25", "rig show {fx}/rig_true.toml", 2, "actuators.max_velocity"),
    case("R26", "rig show {fx}/rig_latin1.toml", 2, "rig_latin1.toml"),
    case(
        "R27", "rig show {w}/rig.toml", 2, "rig.toml", setup=_unreadable("rig.toml", "rig_good.toml"), unprivileged=True
    ),
    case("R28", "rig show {fx}/rig_coincide.toml", 2, "geometry.base_joints"),
    case("R29", "rig show {fx}/rig_planar_singular.toml", 2, "geometry"),
    case("R30", "rig show", 2, "'rig'"),
    case("X-R01", "rig show {fx}/rig_typo.toml", 2, "max_velocty", "max_velocity"),
    case("X-R02", "rig show {fx}/rig_typo_table.toml", 2, "paylod", "payload"),
    case("X-R03", "rig show {fx}/rig_typo_top.toml", 2, "nmae", "name"),
    case("X-R04", "rig show {fx}/rig_huge_acc.toml", 2, "actuators.max_acceleration"),
    case("X-R05", "rig show {fx}/rig_tiny_acc.toml", 2, "actuators.max_acceleration"),
    case("X-R06", "rig show {fx}/rig_mass_true.toml", 2, "platform.mass"),
    case("X-R07", "rig show {fx}/rig_mass_huge.toml", 2, "payload.mass"),
    case("X-R08", "rig show {fx}/rig_inertia_negative.toml", 2, "platform.inertia"),
    case("X-R09", "rig show {fx}/rig_inertia_two.toml", 2, "platform.inertia"),
    case("X-R10", "rig show {fx}/rig_reference_two.toml", 2, "reference_point"),
    case("X-R11", "rig show {fx}/rig_force_negative.toml", 2, "actuators.max_force"),
    case("X-R12", "rig show {fx}/rig_radius_zero.toml", 2, "geometry.platform_radius"),
    case("X-R13", "rig show {fx}/rig_radius_huge.toml", 2, "geometry.base_radius"),
    case("X-R14", "rig show {fx}/rig_height_negative.toml", 2, "geometry.neutral_height"),
    case("X-R15", "rig show {fx}/rig_list6.toml", 0),
    case("X-R16", "rig show {fx}/rig_good.toml --json", 0),
    case("X-R17", "rig show {fx}/rot_rate_zero.toml", 2, "roll.max_rate_deg_s"),
    case("X-R18", "rig show {fx}/rot_min_gt_max.toml", 2, "roll.min_angle_deg"),
    case("X-R19", "rig show {fx}/rot_typo.toml", 2, "max_rate_dg_s", "max_rate_deg_s"),
    case("X-R20", "rig show {fx}/rot_rate_true.toml", 2, "yaw.max_rate_deg_s"),
    case("X-R21", "rig show {fx}/rot_rate_huge.toml", 2, "yaw.max_rate_deg_s"),
]

KINEMATICS = [
    case("K01", "ik --pose 0,0,0,0,0", 2, "--pose"),
    case("K02", "ik --pose a,b,c,d,e,f", 2, "--pose"),
    case("K03", "ik --pose nan,0,0,0,0,0", 2, "--pose"),
    case("K04", "ik --pose 0,0,1,0,0,0", 1, "unreachable", "actuator"),
    case("K05", "ik --pose 1e308,0,0,0,0,0", 1, "unreachable"),
    case("K06", "ik --pose ''", 2, "--pose"),
    case("K07", "ik --rig rotary-3dof", 2, "rotary-3dof"),
    case("K08", "ik --pose 0,0,0,720,0,0", 0),
    case("K09", "ik --rig {fx}/rig_wrong_type.toml", 2, "geometry.platform_radius"),
    case("X-K01", "ik --rig {fx}/rig_true.toml", 2, "actuators.max_velocity"),
    case("X-K02", "ik --pose 0,0,0,0,0,0,0", 2, "--pose"),
    case("X-K03", "ik --pose 0,0,0,0,0,inf", 2, "--pose"),
    case("K10", "fk --lengths 1.6,1.6,1.6,1.6,1.6", 2, "--lengths"),
    case("K11", "fk --lengths 3,1.6,1.6,1.6,1.6,1.6", 1, "actuator 1"),
    case("K12", "fk", 2, "--lengths"),
    case("K13", "fk --lengths inf,1.6,1.6,1.6,1.6,1.6", 2, "--lengths"),
    case("K14", "fk --lengths 1.333,1.933,1.333,1.933,1.333,1.933", 0),
    case("K15", "fk --lengths 1633,1633,1633,1633,1633,1633", 1, "actuator 1"),
    case("K16", "fk --lengths -1.6,1.6,1.6,1.6,1.6,1.6", 1, "actuator 1"),
    case("X-K04", "fk --rig {fx}/rig_str.toml --lengths 1.6,1.6,1.6,1.6,1.6,1.6", 2, "actuators.max_velocity"),
    case("X-K05", "fk --rig rotary-3dof --lengths 1.6,1.6,1.6,1.6,1.6,1.6", 2, "rotary-3dof"),
]

CUE_CASES = [
    case("C01", f"{CUE} --vehicle {{fx}}/missing_fz.csv", 2, "missing_fz.csv", "f_z"),
    case("C02", f"{CUE} --vehicle {{fx}}/nan_cell.csv", 2, "'f_x'", "row 100", "line 102"),
    case("C03", f"{CUE} --vehicle {{fx}}/inf_cell.csv", 2, "'f_y'", "row 150"),
    case("C04", f"{CUE} --vehicle {{fx}}/nonmono_time.csv", 2, "'t'", "row 120"),
    case("C05", f"{CUE} --vehicle {{fx}}/dup_time.csv", 2, "'t'", "row 121"),
    case("C06", f"{CUE} --vehicle {{fx}}/single_row.csv", 2, "single_row.csv"),
    case("C07", f"{CUE} --vehicle {{fx}}/two_rows.csv", 0),
    case("C08", f"{CUE} --vehicle {{fx}}/empty.csv", 2, "empty.csv"),
    case("C09", f"{CUE} --vehicle {{fx}}/header_only.csv", 2, "header_only.csv", "no data rows"),
    case("C10", f"{CUE} --vehicle {{fx}}/garbage.csv", 2, "garbage.csv"),
    case("C11", f"{CUE} --vehicle {{fx}}/adir.csv", 2, "adir.csv", "directory"),
    case("C12", f"{CUE} --vehicle /nonexistent/log.csv", 2, "--vehicle", "/nonexistent/log.csv"),
    case(
        "C13",
        f"{CUE} --vehicle {{w}}/unreadable.csv",
        2,
        "unreadable.csv",
        setup=_unreadable("unreadable.csv"),
        unprivileged=True,
    ),
    case("C14", f"{CUE} --vehicle {{fx}}/wrong_ext.txt", 2, "wrong_ext.txt", ".txt"),
    case("C15", f"{CUE} --vehicle {{fx}}/deg_large.csv", 2, "'pitch'", "--allow-implausible", warning=None),
    case("C15b", f"{CUE} --vehicle {{fx}}/deg_small.csv", 0, "degree", warning=True),
    case("C16", f"{CUE} --vehicle {{fx}}/g_units.csv", 0, "f_z", warning=True),
    case("C17", f"{CUE} --vehicle {{fx}}/both_units.csv", 2, "'roll'", "'roll_deg'"),
    case("C18", f"{CUE} --vehicle {{fx}}/partial_pdot.csv", 2, "q_dot"),
    case("C19", f"{CUE} --vehicle {{fx}}/text_cell.csv", 2, "'f_x'", "row 42", "'abc'"),
    case("C20", f"{CUE} --vehicle {{fx}}/dup_header.csv", 2, "dup_header.csv", "f_"),
    case("C21", f"{CUE} --vehicle {{fx}}/fx1e30.csv", 2, "'f_x'", "--allow-implausible"),
    case("C22", f"{CUE} --vehicle {{fx}}/p1e6.csv", 2, "'p'", "--allow-implausible"),
    case("C23", f"{CUE} --vehicle {{fx}}/gap.csv", 2, "'t'", "row 150", "--max-gap", warning=None),
    case("C24", f"{CUE} --vehicle {{fx}}/t_tiny.csv", 0, "time", warning=True),
    case("C25", f"{CUE} --vehicle {{fx}}/ms.csv", 2, "'t'", warning=None),
    case("C25b", f"{CUE} --vehicle {{fx}}/us.csv", 2, "'t'", warning=None),
    case("C26", f"{CUE} --vehicle {{fx}}/semicolon.csv", 2, "semicolon.csv", "'t'"),
    case("C27", f"{CUE} --vehicle {{fx}}/bom.csv", 0),
    case("C28", f"{CUE} --vehicle {{fx}}/latin1.csv", 2, "latin1.csv"),
    case("C29", f"{CUE} --vehicle {{fx}}/negative_t.csv", 0),
    case("C30", f"{CUE} --vehicle {{fx}}/missing_r.parquet", 2, "missing_r.parquet", "'r'"),
    case("C31", f"{CUE} --vehicle {{fx}}/nan.parquet", 2, "'q'", "row 10"),
    case("C32", f"{CUE} --vehicle {{fx}}/inf.parquet", 2, "'q'", "row 10"),
    case("C33", f"{CUE} --vehicle {{fx}}/str_col.parquet", 0),
    case("C34", f"{CUE} --vehicle {{fx}}/bool_col.parquet", 2, "'f_x'", "bool"),
    case("C35", f"{CUE} --vehicle {{fx}}/nonmono.parquet", 2, "'t'", "row 120"),
    case("C36", f"{CUE} --vehicle {{fx}}/zero_rows.parquet", 2, "zero_rows.parquet"),
    case("C37", f"{CUE} --vehicle {{fx}}/datetime_t.parquet", 2, "'t'", "datetime"),
    case("C38", f"{CUE} --vehicle {{fx}}/empty.parquet", 2, "empty.parquet"),
    case("C39", f"{CUE} --vehicle {{fx}}/garbage.parquet", 2, "garbage.parquet"),
    case("C40", f"{CUE} --vehicle {{fx}}/truncated.parquet", 2, "truncated.parquet"),
    case("C41", f"{CUE} --vehicle {LOG} --duration -1", 2, "--duration"),
    case("C42", f"{CUE} --vehicle {LOG} --duration 0", 2, "--duration"),
    case("C43", f"{CUE} --vehicle {LOG} --duration nan", 2, "--duration"),
    case("C44", f"{CUE} --vehicle {LOG} --duration 1e-9", 2, "--duration"),
    case("C45", f"{CUE} --vehicle {LOG} --format xml", 2, "--format"),
    case("C46", f"{CUE} --rate 0", 2, "--rate"),
    case("C47", f"{CUE} --rate -5", 2, "--rate"),
    case("C48", f"{CUE} --rate nan", 2, "--rate"),
    case("C49", f"{CUE} --rate 1e9", 2, "--rate", "1000"),
    case("C50", f"{CUE} --vehicle jsbsim:no-such-scenario", 2, "no-such-scenario"),
    case("C51", f"{CUE} --vehicle jsbsim:/etc/passwd", 2, "/etc/passwd"),
    case("C52", f"{CUE} --vehicle {LOG} --rig rotary-3dof", 2, "rotary-3dof"),
    case("C53", f"{CUE} --vehicle {LOG} --washout {{fx}}/wo_unstable.toml", 2, "tilt.roll"),
    case("C54", f"{CUE} --vehicle {LOG} --washout {{fx}}/wo_unknown_key.toml", 2, "input.bogus"),
    case("C55", f"{CUE} --vehicle {LOG} --washout {{fx}}/wo_missing_table.toml", 2, "rotational.yaw"),
    case("C56", f"{CUE} --vehicle {LOG} --washout {{fx}}/wo_wrong_type.toml", 2, "input.specific_force_gain"),
    case("C57", f"{CUE} --vehicle {LOG} --washout {{fx}}/wo_nan_gain.toml", 2, "input.specific_force_gain"),
    case("C58", f"{CUE} --vehicle {LOG} --washout {{fx}}/wo_gain_1e6.toml", 2, "input.specific_force_gain"),
    case("C59", f"{CUE} --vehicle {LOG} --washout {{fx}}/wo_zero_den.toml", 2, "rotational.roll.den"),
    case("C60", f"{CUE} --vehicle {LOG} --washout {{fx}}/wo_negative_ratelimit.toml", 2, "tilt.roll.rate_limit_deg_s"),
    case("C61", f"{CUE} --vehicle {LOG} --washout no-such-washout", 2, "no-such-washout"),
    case("C62", f"{CUE} --vehicle {LOG} --rig {{fx}}/rig_tiny.toml", 2, "actuators.max_velocity"),
    case("C63", f"cue --no-report --vehicle {LOG} --out {{w}}/existing_file", 2, "--out", setup=_file("existing_file")),
    case(
        "C64",
        f"cue --no-report --vehicle {LOG} --out {{w}}/ro_dir/sub",
        2,
        "--out",
        setup=_read_only_dir(),
        unprivileged=True,
    ),
    case("C65", f"cue --no-report --vehicle {LOG} --out ''", 2, "--out"),
    case(
        "C66", "cue --no-report --force --vehicle {fx}/nan_cell.csv --out {w}/prev", 2, "'f_x'", setup=_previous_run()
    ),
    case(
        "C66b",
        "cue --no-report --vehicle {fx}/nan_cell.csv --out {w}/prev",
        2,
        "--out",
        "--force",
        setup=_previous_run(),
    ),
    case(
        "C67",
        f"cue --no-report --vehicle {LOG} --out {{w}}/existing_file2/sub",
        2,
        "--out",
        setup=_file("existing_file2"),
    ),
    case(
        "C68",
        "cue --no-report --vehicle {w}/unreadable.csv --out {w}/ro_dir/sub",
        2,
        setup=_read_only_dir("ro_dir", _unreadable("unreadable.csv")),
        unprivileged=True,
    ),
    case("X-C01", f"cue --no-report --vehicle {LOG} --out {{w}}/prev", 2, "--out", "--force", setup=_previous_run()),
    case("X-C02", f"cue --no-report --vehicle {LOG} --out {{w}}/adir", 2, "--out", setup=_a_dir("adir")),
    case("X-C03", f"{CUE} --vehicle {{fx}}/fx1e30_one_row.csv", 2, "'f_x'", "row 77", "line 79"),
    case("X-C04", f"{CUE} --vehicle {{fx}}/q25.csv", 2, "'q'", "row 50"),
    case("X-C05", f"{CUE} --vehicle {{fx}}/q25.csv --allow-implausible", 0, warning=None),
    case("X-C06", f"{CUE} --vehicle {{fx}}/pitch2.csv", 2, "'pitch'", warning=None),
    case("X-C07", f"{CUE} --vehicle {{fx}}/pdot_huge.csv", 2, "'p_dot'"),
    case("X-C08", f"{CUE} --vehicle {{fx}}/t_huge.csv", 2, "'t'"),
    case("X-C09", f"{CUE} --vehicle {{fx}}/gap_0p6.csv", 2, "'t'", "--max-gap"),
    case("X-C10", f"{CUE} --vehicle {{fx}}/gap_0p6.csv --max-gap 1", 0),
    case("X-C11", f"{CUE} --vehicle {{fx}}/gap.csv --max-gap -1", 2, "--max-gap"),
    case("X-C12", f"{CUE} --vehicle {{fx}}/fx1e30.parquet", 2, "'f_x'", "--allow-implausible"),
    case("X-C13", f"{CUE} --vehicle {LOG} --start -1", 2, "--start"),
    case("X-C14", f"{CUE} --vehicle {LOG} --start 100", 2, "--start"),
    case(
        "X-C15", f"{CUE} --vehicle {LOG} --washout {{fx}}/wo_typo.toml", 2, "specific_force_gian", "specific_force_gain"
    ),
    case("X-C16", f"{CUE} --vehicle {LOG} --washout {{fx}}/wo_gain_true.toml", 2, "input.specific_force_gain"),
    case("X-C17", f"{CUE} --vehicle {LOG} --washout {{fx}}/wo_gain_str.toml", 2, "input.specific_force_gain"),
    case("X-C18", f"{CUE} --vehicle {LOG} --washout {{fx}}/wo_ratelimit_huge.toml", 2, "tilt.roll.rate_limit_deg_s"),
    case("X-C19", f"{CUE} --vehicle {LOG} --washout {{fx}}/wo_angular_gain_1e6.toml", 2, "input.angular_velocity_gain"),
    case("X-C20", f"{CUE} --vehicle {LOG} --rig {{fx}}/rig_true.toml", 2, "actuators.max_velocity"),
    case("X-C21", f"{CUE} --vehicle {LOG} --cueing bogus", 2, "--cueing", "bogus"),
    case("X-C22", f"{CUE} --vehicle {LOG} --cueing classical:paper-000 --washout paper-000", 2, "--washout"),
    case("X-C23", f"{CUE} --vehicle {LOG} --rate 1e9", 0),  # a log: --rate is for JSBSim sources only
    case("X-C24", f"{CUE} --vehicle {LOG} --rate abc", 2, "--rate"),
    case("X-C25", f"{CUE} --vehicle {LOG}", 0),
    case("X-C26", f"{CUE} --vehicle {{fx}}/deg_large.csv --allow-implausible", 0, warning=None),
]

IDENTIFY = [
    case("I01", "identify", 2, "--input"),
    case("I02", "identify --input /nonexistent.csv", 2, "/nonexistent.csv"),
    case("I03", "identify --input {fx}/id_missing_output.csv", 2, "'output'"),
    case("I04", "identify --input {fx}/id_gap.csv", 2, "'time'", "row 500"),
    case("I05", "identify --input {fx}/id_single.csv", 2, "id_single.csv"),
    case("I06", "identify --input {fx}/id_nan.csv", 2, "'input'", "row 7"),
    case("I07", "identify --input {fx}/id_const.csv", 2, "id_const.csv", "excite"),
    case("I08", "identify --input {fx}/id_good.csv --na -1", 2, "--na"),
    case("I09", "identify --input {fx}/id_good.csv --na 1000 --nb 1000", 2, "id_good.csv"),
    case("I10", "identify --input {fx}/id_garbage.csv", 2, "id_garbage.csv"),
    case("I11", "identify --input {fx}/id_empty.csv", 2, "id_empty.csv"),
    case("I12", "identify --input {fx}/id_good.csv --validate {fx}/id_other_ts.csv", 2, "id_other_ts.csv", "0.02"),
    case("I13", "identify --input {fx}/id_dup_time.csv", 2, "'time'", "row 10"),
    case("I14", "identify --input {fx}/id_5rows.csv", 2, "id_5rows.csv"),
    case("I15", "identify --input {fx}/id_huge.csv", 2, "id_huge.csv"),
    case("I16", "identify --input {fx}/adir.csv", 2, "adir.csv", "directory"),
    case(
        "I17",
        "identify --input {w}/unreadable.csv",
        2,
        "unreadable.csv",
        setup=_unreadable("unreadable.csv", "id_good.csv"),
        unprivileged=True,
    ),
    case("I18", "identify --input {fx}/id_good.csv --nk -3", 2, "--nk"),
    case("I19", "identify --input {fx}/id_good.csv --na abc", 2, "--na"),
    case("X-I01", "identify --input {fx}/id_good.csv", 0),
    case("X-I02", "identify --input {fx}/id_good.csv --nb -2", 2, "--nb"),
    case("X-I03", "identify --input {fx}/id_text.csv", 2, "'output'", "row 3"),
]

DRIVE_CASES = [
    case("D01", "drive --source bogus://x", 2, "--source", "bogus://x"),
    case("D02", "drive --source fgnetfdm://127.0.0.1:99999", 2, "--source", "99999"),
    case("D03", "drive --source fgnetfdm://127.0.0.1:abc", 2, "--source"),
    case("D04", "drive --source fgnetfdm://8.8.8.8:5500 --duration 0.3", 2, "--source", "8.8.8.8"),
    case("D05", "drive --source fgnetfdm://nonexistent.invalid:5500", 2, "--source", "nonexistent.invalid"),
    case(
        "D06",
        "drive --source fgnetfdm://127.0.0.1:45999 --duration 0.3",
        2,
        "--source",
        "45999",
        setup=_port_in_use(45999),
    ),
    case("D07", "drive --source xplane://127.0.0.1:abc", 2, "--source"),
    case("D08", "drive --source xplane://127.0.0.1:49000?listen=abc", 2, "--source", "listen"),
    case("D09", "drive --source xplane://127.0.0.1:49000?bind=999.1.1.1", 2, "--source", "999.1.1.1"),
    case("D10", "drive --source replay:/nonexistent.csv", 2, "--source", "/nonexistent.csv"),
    case("D11", "drive --source replay:{fx}/good.csv?speed=0", 2, "--source", "speed"),
    case("D12", "drive --source replay:{fx}/good.csv?speed=abc", 2, "--source", "speed"),
    case("D13", "drive --source replay:{fx}/garbage.csv", 2, "garbage.csv"),
    case("D14", f"{DRIVE} --rate 0", 2, "--rate", "1000"),
    case("D15", f"{DRIVE} --rate 59", 2, "--rate"),
    case("D16", f"{DRIVE} --rate 1001", 2, "--rate", "1000"),
    case("D17", f"{DRIVE} --rate nan", 2, "--rate"),
    case("D18", f"{DRIVE} --rate inf", 2, "--rate"),
    case("D19", f"{DRIVE} --rate abc", 2, "--rate"),
    case("D20", f"{DRIVE} --sink bogus:x", 2, "--sink", "bogus:x"),
    case("D21", f"{DRIVE} --sink udp://127.0.0.1:99999", 2, "--sink", "99999"),
    case("D22", f"{DRIVE} --sink 'udp://127.0.0.1:4123?format=<Axis9a>'", 2, "--sink", "Axis9a"),
    case("D23", f"{DRIVE} --sink 'udp://127.0.0.1:4123?format={SIX}&bits=99'", 2, "--sink", "bits"),
    case("D24", f"{DRIVE} --sink 'udp://127.0.0.1:4123?format={SIX}&bits=abc'", 2, "--sink", "bits"),
    case("D25", f"{DRIVE} --sink 'udp://127.0.0.1:4123?format={SIX}&encoding=base64'", 2, "--sink", "encoding"),
    case("D26", f"{DRIVE} --sink 'udp://127.0.0.1:4123?format=hello'", 2, "--sink", "placeholder"),
    case("D27", f"{DRIVE} --sink serial:///dev/nonexistent", 2, "--sink", "/dev/nonexistent"),
    case("D28", f"{DRIVE} --sink file:", 2, "--sink"),
    case("D29", f"{DRIVE} --sink file:/nonexistent/dir/x.csv", 2, "--sink", "/nonexistent/dir"),
    case("D30", f"{DRIVE} --sink file:{{fx}}/adir.csv", 2, "--sink", "adir.csv"),
    case("D31", f"{DRIVE} --sink file:{{w}}/drive.csv", 2, "--sink", "--force", setup=_file("drive.csv")),
    case("D32", f"{DRIVE} --stats {{fx}}/adir.csv", 2, "--stats"),
    case("D33", f"{DRIVE} --stats /nonexistent/stats.json", 2, "--stats"),
    case("D33b", f"{DRIVE} --stats {{w}}/stats.json", 2, "--stats", "--force", setup=_file("stats.json")),
    case("D34", f"{DRIVE} --accept-from 1.2.3.4", 2, "--accept-from", "replay:"),
    case("D35", f"{DRIVE} --accept-from 1.2.3.4:abc", 2, "--accept-from"),
    case("D36", f"{DRIVE} --accept-from 1.2.3.4:99999", 2, "--accept-from"),
    case("D37", f"{DRIVE} --telemetry-timeout 0", 2, "--telemetry-timeout"),
    case("D38", f"{DRIVE} --telemetry-timeout -1", 2, "--telemetry-timeout"),
    case("D39", f"{DRIVE} --telemetry-timeout nan", 2, "--telemetry-timeout"),
    case("D40", f"{DRIVE} --priority 0", 0, "priority", warning=True),
    case("D41", f"{DRIVE} --priority 100", 0, "priority", warning=True),
    case("D42", f"{DRIVE} --duration -1", 2, "--duration"),
    case("D43", f"{DRIVE} --duration nan", 2, "--duration"),
    case("D44", f"{DRIVE} --sink udp://nonexistent.invalid:7000", 2, "--sink", "nonexistent.invalid"),
    case("D45", f"{DRIVE} --sink udp://127.0.0.1:0", 2, "--sink", "port"),
    case("D46", f"{DRIVE} --rig rotary-3dof", 2, "--plant"),
    case("D47", f"{DRIVE} --washout {{fx}}/wo_unstable.toml", 2, "tilt.roll"),
    case("D48", "drive --source fgnetfdm://[::1]:5500", 2, "--source"),
    case("D49", f"{DRIVE} --sink file:{{w}}/ro_dir/x.csv", 2, "--sink", setup=_read_only_dir(), unprivileged=True),
    case("D50", f"{DRIVE} --stats {{w}}/ro_dir/stats.json", 2, "--stats", setup=_read_only_dir(), unprivileged=True),
    case("D51", f"{DRIVE} --sink 'serial:///dev/ttyS99?baud=abc'", 2, "--sink", "baud"),
    case("D52", f"{DRIVE} --sink 'udp://127.0.0.1:4123?format={SIX}€'", 2, "--sink"),
    case("D53", f"{DRIVE} --rig {{fx}}/rig_tiny.toml", 2, "actuators.max_velocity"),
    case("D54", "drive --source fgnetfdm://127.0.0.1:0 --duration 0.3", 0),
    case("D55", "drive --source fgnetfdm://127.0.0.1:0 --accept-from 'not an ip!'", 2, "--accept-from", "not an ip!"),
    case("D56", "drive --source fgnetfdm://127.0.0.1:0 --accept-from 1.2.3.4:abc", 2, "--accept-from"),
    case("D57", "drive --source fgnetfdm://127.0.0.1:0 --accept-from 1.2.3.4:99999", 2, "--accept-from"),
    case("D58", "drive --source fgnetfdm://127.0.0.1:0 --accept-from 127.0.0.1:-5", 2, "--accept-from"),
    case("D59", "drive --source fgnetfdm://127.0.0.1:0 --accept-from ::1", 2, "--accept-from"),
    case("X-D01", f"{DRIVE} --rig {{fx}}/rig_true.toml", 2, "actuators.max_velocity"),
    case("X-D02", f"{DRIVE} --rig no-such-rig", 2, "no-such-rig"),
    case("X-D03", f"{DRIVE} --cueing bogus", 2, "--cueing"),
    case("X-D04", f"{DRIVE} --dashboard 127.0.0.1:99999", 2, "--dashboard"),
    case("X-D05", f"{DRIVE} --plant sim", 2, "--plant"),
    case("X-D06", f"{DRIVE} --sink file:{{w}}/drive.csv --force", 0, setup=_file("drive.csv"), replaces=("drive.csv",)),
    case("X-D07", f"{DRIVE} --rig {{fx}}/rig_huge.toml", 2, "actuators.max_velocity"),
    case("X-D08", f"{DRIVE} --sink 'udp://127.0.0.1:4123?bogus=1'", 2, "--sink", "bogus"),
    case("X-D09", "drive --source replay:{fx}/fx1e30.csv --duration 0.3", 2, "'f_x'"),
    case("X-D10", f"{DRIVE} --feedback bogus://x", 2, "--feedback"),
]

STREAM_CASES = [
    case("S01", f"{STREAM} --to 127.0.0.1", 2, "--to"),
    case("S02", f"{STREAM} --to 127.0.0.1:0", 2, "--to"),
    case("S03", f"{STREAM} --to :5500", 2, "--to"),
    case("S04", f"{STREAM} --rate 0", 2, "--rate", "1000"),
    case("S05", f"{STREAM} --speed 0", 2, "--speed"),
    case("S06", f"{STREAM} --speed nan", 2, "--speed"),
    case("S07", f"{STREAM} --speed -1", 2, "--speed"),
    case("S08", "stream --vehicle {fx}/garbage.csv --to 127.0.0.1:9", 2, "garbage.csv"),
    case("S09", f"{STREAM} --to nonexistent.invalid:5500", 2, "--to", "cannot resolve host 'nonexistent.invalid'"),
    case("S10", f"{STREAM} --rate nan", 2, "--rate"),
    case("S11", f"{STREAM} --speed inf", 2, "--speed", "100"),
    case("S12", "stream --to 127.0.0.1:9 --rate 1e9", 2, "--rate", "1000"),
    case("X-S01", f"{STREAM} --rate 5000", 2, "--rate", "1000"),
    case("X-S02", f"{STREAM} --speed 1000", 2, "--speed", "100"),
    case("X-S03", f"{STREAM} --to 127.0.0.1:70000", 2, "--to"),
    case("X-S04", "stream --vehicle {fx}/fx1e30.csv --to 127.0.0.1:9", 2, "'f_x'"),
    case("X-S05", "stream --vehicle {fx}/adir.csv --to 127.0.0.1:9", 2, "adir.csv"),
    case("X-S06", f"{STREAM} --duration -1", 2, "--duration"),
    case("X-S07", "stream --vehicle jsbsim:b737-takeoff --to 127.0.0.1:9 --rate 1001", 2, "--rate"),
    case("X-S08", f"{STREAM} --rate 1000", 0),
]

REPORT_CASES = [
    case("P01", "report /nonexistent/run", 2, "/nonexistent/run"),
    case("P02", "report {fx}/empty_run", 2, "empty_run"),
    case("P03", "report {fx}/garbage_run", 2, "summary.json"),
    case("P04", "report {fx}/cue_run --out {w}/adir", 2, "--out", setup=_a_dir("adir")),
    case("P05", "report {fx}/trunc_run --out {w}/r.html", 2, "cue.parquet"),
    case("P06", "report {fx}/cue_run --out {w}/old.html", 2, "--out", "--force", setup=_file("old.html")),
    case("X-P01", "report {fx}/brace_run", 2, "summary.json"),
    case("X-P02", "report {fx}/list_run", 2, "summary.json"),
    case("X-P03", "report {fx}/killed_drive --out {w}/k.html", 0, "incomplete run (not parked)", warning=None),
    # A log from before headers and end markers: cannot tell a killed run from a finished one (H4: no warning).
    case("X-P03b", "report {fx}/killed_drive_legacy --out {w}/k.html", 0, warning=None),
    case("X-P04", "report {fx}/cue_run --out /nonexistent/dir/r.html", 2, "--out"),
    case("X-P05", "report {fx}/cue_run --video {w}/v.avi", 2, "--video"),
    case("X-P06", "report {fx}/cue_run --video {w}/v.mp4 --fps 1000", 2, "--fps"),
    case("X-P07", "report {fx}/cue_run --video {w}/v.mp4 --speed 1e9", 2, "--speed"),
    case("X-P08", "report {fx}/cue_run --video {w}/v.mp4 --size 12x", 2, "--size"),
    case("X-P09", "report {fx}/cue_run --rig no-such-rig --out {w}/k.html", 2, "no-such-rig"),
    case("X-P11", "report {fx}/mixed_run --out {w}/r.html", 2, "summary.json"),
    case("X-P12", "report {fx}/cue_run --out {w}/r.html", 0),
    case("X-P10", "report {fx}/good.csv", 2, "good.csv"),
]

TOP_LEVEL = [
    case("T01", "frobnicate", 2, "frobnicate"),
    case("T02", "cue --frob", 2, "--frob"),
    case("T03", "cue --rate", 2, "--rate"),
    case("X-T01", "--frob", 2, "--frob"),
    case("X-T02", "rig", 0),
    case("X-T03", "rig frob", 2, "frob"),
    case("X-T04", "ik --pose", 2, "--pose"),
]

#: The other rate options (every rate option has a bound in its --help and a one-line error beyond it).
OTHER_RATES = [
    case("X-E01", "rig-emulator --listen udp://127.0.0.1:0 --rate 1e9 --duration 0.1", 2, "--rate", "10000"),
    case("X-E02", "rig-emulator --listen udp://127.0.0.1:0 --step-rate 0 --duration 0.1", 2, "--step-rate"),
    case("X-E03", "rig-emulator --listen udp://127.0.0.1:0 --rate nan --duration 0.1", 2, "--rate"),
    case("X-E04", "tune --rate 1e9 --out {w}/tuned --evaluations 2", 2, "--rate", "1000"),
    case("X-E05", "tune --rate 0 --out {w}/tuned --evaluations 2", 2, "--rate"),
]

CASES: list[Case] = (
    OTHER_RATES + RIG_SHOW + KINEMATICS + CUE_CASES + IDENTIFY + DRIVE_CASES + STREAM_CASES + REPORT_CASES + TOP_LEVEL
)


# ----------------------------------------------------------------------------- running a case


class CaseTimeout(BaseException):
    """A case ran past :data:`CASE_TIMEOUT_S` (BaseException: nothing in the CLI may swallow it)."""


@contextmanager
def time_limit(seconds: float):
    """Raise :class:`CaseTimeout` in this thread after ``seconds`` (a hang fails the case, CI goes on)."""

    def expired(signum, frame):
        raise CaseTimeout(f"still running after {seconds} s")

    previous = signal.signal(signal.SIGALRM, expired)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def snapshot(root: Path) -> dict[str, str]:
    """Every entry under ``root``: relative path -> sha256 of a file, or ``"dir"``."""
    out = {}
    for path in sorted(root.rglob("*")):
        rel = str(path.relative_to(root))
        try:
            out[rel] = "dir" if path.is_dir() else hashlib.sha256(path.read_bytes()).hexdigest()
        except PermissionError:  # an unreadable fixture (as a user other than root): its size and time then
            st = path.stat()
            out[rel] = f"unreadable {st.st_size} {st.st_mtime_ns}"
    return out


def run_cli(argv: list[str]) -> int:
    """``motionbase ARGV`` in this process: its exit code."""
    from motionbase.cli import main

    try:
        main(argv)
    except SystemExit as done:
        return 0 if done.code is None else int(done.code)
    return 0


@dataclass
class Outcome:
    code: int
    stdout: str
    stderr: str
    before: dict[str, str]
    after: dict[str, str]
    fixtures_changed: list[str]


def run_case(c: Case, fx: Path, w: Path, capfd) -> Outcome:
    """Run one case in ``w`` (its setup first): exit code, output, and the files before and after."""
    if c.setup is not None:
        c.setup(fx, w)
    argv = [a.format(fx=fx, w=w) for a in c.argv]
    fx_before, before = snapshot(fx), snapshot(w)
    capfd.readouterr()
    cwd = os.getcwd()
    os.chdir(w)
    try:
        with time_limit(CASE_TIMEOUT_S), warnings.catch_warnings():
            warnings.simplefilter("default")  # as a user's python: pytest's own filters would turn some to errors
            code = run_cli(argv)
    finally:
        os.chdir(cwd)
        while _HELD:
            _HELD.pop().close()
    out, err = capfd.readouterr()
    fx_after = snapshot(fx)
    changed = sorted(k for k in set(fx_before) | set(fx_after) if fx_before.get(k) != fx_after.get(k))
    after = snapshot(w)
    for path in [w, *w.rglob("*")]:  # give back what a setup took away, so that the directory can be removed
        path.chmod(0o700 if path.is_dir() else 0o600)
    return Outcome(code, out, err, before, after, changed)


#: An error line that starts with a Python parameter name (``sample_rate_hz: ...``, ``out_path must ...``).
INTERNAL_NAME = re.compile(r"^error: ([a-z]+_[a-z0-9_]*)(:| must)")


def problems(c: Case, o: Outcome) -> list[str]:
    """What is wrong with an outcome (empty: the case passes)."""
    found = []
    lines = [line for line in o.stderr.splitlines() if line.strip()]
    errors = [line for line in lines if line.startswith("error: ")]
    warns = [line for line in lines if line.startswith("warning: ")]
    if o.code != c.code:
        found.append(f"exit {o.code}, expected {c.code}")
    for leak in ("Traceback", "constrained-float", "RuntimeWarning"):
        if leak in o.stderr or leak in o.stdout:
            found.append(f"{leak!r} printed")
    if c.warning is True and not warns:
        found.append("no warning: line")
    if c.warning is False and warns:
        found.append(f"unexpected warning: {warns}")
    if c.code != 0:
        if len(errors) != 1:
            found.append(f"{len(errors)} error: lines")
        others = [line for line in lines if not line.startswith(("error: ", "warning: "))]
        if others:
            found.append(f"other stderr lines: {others[:3]}")
        line = errors[0] if errors else ""
        m = INTERNAL_NAME.match(line)
        if m:
            found.append(f"names the Python parameter {m.group(1)!r}")
        missing = [n for n in c.names if n not in line]
        if missing:
            found.append(f"error line lacks {missing}")
    else:
        if errors:
            found.append(f"error: line on success: {errors}")
        text = "\n".join(warns) if c.warning else o.stdout + o.stderr
        missing = [n for n in c.names if n not in text]
        if missing:
            found.append(f"output lacks {missing}")
    if o.fixtures_changed:
        found.append(f"fixtures changed: {o.fixtures_changed}")
    changed = [k for k, v in o.before.items() if o.after.get(k) != v and k not in c.replaces]
    if changed:
        found.append(f"existing files changed or removed: {changed}")
    if o.code != 0:
        new = sorted(set(o.after) - set(o.before))
        if new:
            found.append(f"a failed run left {new}")
    return found


def describe(c: Case, o: Outcome) -> str:
    tail = o.stderr.strip().splitlines()[-3:]
    return f"{c.id}: motionbase {shlex.join(c.argv)}\n  got exit {o.code}, stderr {tail}"


# ----------------------------------------------------------------------------- the tests


@pytest.fixture(scope="module")
def fx(tmp_path_factory) -> Path:
    return make_run_dirs(make_fixtures(tmp_path_factory.mktemp("bad_inputs") / "fx"))


def make_run_dirs(fx: Path) -> Path:
    """A real cue run (``cue_run``), one with its table cut in half (``trunc_run``, review P05) and one whose
    summary is another run's (``mixed_run``, what a kill between two renames used to leave)."""
    import shutil

    assert run_cli(["cue", "--vehicle", str(fx / "good.csv"), "--out", str(fx / "cue_run"), "--no-report"]) == 0
    for name in ("trunc_run", "mixed_run"):
        shutil.copytree(fx / "cue_run", fx / name)
    table = fx / "trunc_run" / "cue.parquet"
    table.write_bytes(table.read_bytes()[: table.stat().st_size // 2])
    summary = fx / "mixed_run" / "summary.json"
    summary.write_text(summary.read_text().replace('"duration_s": ', '"duration_s": 55.0, "was": ', 1))
    return fx


def test_the_table_is_large_and_its_ids_unique():
    ids = [c.id for c in CASES]
    assert len(ids) == len(set(ids))
    assert len(CASES) >= 150
    commands = {c.command for c in CASES}
    assert commands >= {"rig show", "ik", "fk", "cue", "identify", "drive", "stream", "report", "top level"}


def _runs_whole(c: Case) -> bool:
    """A case that runs a whole command to the end (a cue with figures, a drive that parks): seconds, not ms."""
    return c.code == 0 and c.command in ("cue", "drive", "stream", "report", "identify")


@pytest.mark.parametrize("c", [pytest.param(c, id=c.id, marks=[pytest.mark.slow] * _runs_whole(c)) for c in CASES])
def test_bad_input(c: Case, fx: Path, tmp_path: Path, capfd):
    if c.unprivileged and os.geteuid() == 0:
        pytest.skip("root reads and writes any file")
    o = run_case(c, fx, tmp_path, capfd)
    found = problems(c, o)
    assert not found, describe(c, o) + "\n  " + "\n  ".join(found)


# ----------------------------------------------------------------------------- interrupts and warnings


def _interrupt(*args, **kwargs):
    raise KeyboardInterrupt


@pytest.mark.parametrize(
    ("target", "argv"),
    [
        ("motionbase.cli.app.with_dashboard_default", ["rig", "list"]),  # before parsing
        ("motionbase.rigs.load_rig", ["rig", "show", "electric-6dof"]),  # while a command runs
        ("motionbase.platform.loader.load_stewart_rig", ["ik"]),
        ("motionbase.rotary.identification.identify_file", ["identify", "--input", "x.csv"]),
    ],
)
def test_ctrl_c_anywhere_in_process_is_error_aborted_and_130(monkeypatch, capfd, target, argv):
    import motionbase.cli  # noqa: F401  (every command registered)
    import motionbase.platform.loader  # noqa: F401
    import motionbase.rotary.identification  # noqa: F401

    module, _, name = target.rpartition(".")
    monkeypatch.setattr(sys.modules[module], name, _interrupt)  # by module: motionbase.cli.app is also a Typer
    capfd.readouterr()
    assert run_cli(argv) == 130
    out, err = capfd.readouterr()
    assert err == "error: aborted\n"


def test_float_warnings_are_held_back_on_a_user_error_and_shown_on_success(monkeypatch, capfd):
    from motionbase.errors import DataError

    def overflowing(fail: bool):
        def identify_file(*args, **kwargs):
            np.float64(1e308) * np.float64(10.0)  # RuntimeWarning: overflow encountered
            if fail:
                raise DataError("x.csv: column 'output', row 3: not a number")
            return {
                "a": [1.0],
                "b": [1.0],
                "sample_time_s": 0.01,
                "fit_pct": 1.0,
                "fit_data": "estimation",
                "estimation_fit_pct": 1.0,
            }

        return identify_file

    import motionbase.cli  # noqa: F401
    from motionbase.rotary import identification

    with warnings.catch_warnings(record=True) as shown:  # what main() passes on to Python's warning display
        warnings.simplefilter("always")
        monkeypatch.setattr(identification, "identify_file", overflowing(True))
        capfd.readouterr()
        assert run_cli(["identify", "--input", "x.csv"]) == 2
        _, err = capfd.readouterr()
        assert err == "error: x.csv: column 'output', row 3: not a number\n" and not shown
        monkeypatch.setattr(identification, "identify_file", overflowing(False))
        assert run_cli(["identify", "--input", "x.csv"]) == 0
        # A successful run still shows what numpy said (after the command).
        assert [w.category for w in shown] == [RuntimeWarning] and "overflow" in str(shown[0].message)


def _subprocess(args: list[str], cwd: Path, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], cwd=cwd, capture_output=True, text=True, timeout=300, **kw)


IMPORT_INTERRUPT = """
import sys
class Interrupt:  # Ctrl-C while rich is imported (the review's traceback came from rich/color.py)
    def find_spec(self, name, path=None, target=None):
        if name == "rich.console":
            raise KeyboardInterrupt
sys.meta_path.insert(0, Interrupt())
from motionbase.cli import main
main()
"""


@pytest.mark.slow
def test_ctrl_c_while_importing_is_error_aborted_and_130(tmp_path):
    proc = _subprocess(["-c", IMPORT_INTERRUPT, "rig", "list"], tmp_path)
    assert (proc.returncode, proc.stderr) == (130, "error: aborted\n")


@pytest.mark.slow
def test_a_real_sigint_during_a_cue_is_error_aborted_130_and_leaves_nothing(tmp_path):
    proc = subprocess.Popen(
        [sys.executable, "-m", "motionbase.cli", "cue", "--vehicle", "jsbsim:b737-takeoff", "--out", "run"],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        proc.wait(timeout=4.0)  # importing, flying the take-off, or cueing it by now
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    if proc.returncode == 0:
        pytest.skip("the cue finished before the interrupt")
    assert (proc.returncode, err) == (130, "error: aborted\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == []


@pytest.mark.slow
@pytest.mark.parametrize("command", ["cue", "stream"])
def test_a_jsbsim_rate_of_1e9_is_one_line_in_a_real_process(tmp_path, command):
    """Formerly 5.7 GB and a 57-line MemoryError traceback (review C49, S12)."""
    extra = ["--out", "run"] if command == "cue" else ["--to", "127.0.0.1:9"]
    proc = _subprocess(["-m", "motionbase.cli", command, "--rate", "1e9", *extra], tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith("error: --rate: ") and proc.stderr.count("\n") == 1, proc.stderr
    assert "1000" in proc.stderr and not list(tmp_path.iterdir())
