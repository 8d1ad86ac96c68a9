"""The CLI end to end, in a real subprocess: output, JSON keys, exit codes, one-line errors."""

import json
import subprocess
import sys

import numpy as np
import pytest

from motionbase.platform.kinematics import actuator_lengths


def run(*args):
    proc = subprocess.run([sys.executable, "-m", "motionbase.cli", *args], capture_output=True, text=True, timeout=120)
    return proc.returncode, proc.stdout, proc.stderr


def assert_one_line_error(code, err, pattern):
    assert code != 0
    lines = [l for l in err.strip().splitlines() if l.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith("error: ")
    assert pattern in lines[0]
    assert "Traceback" not in err


@pytest.mark.slow
def test_rig_show_json(electric):
    code, out, _ = run("rig", "show", "electric-6dof", "--json")
    assert code == 0
    data = json.loads(out)
    for key in ("base_joints", "platform_joints", "neutral_position", "neutral_lengths", "min_length", "max_length"):
        assert key in data
    assert np.array(data["base_joints"]).shape == (6, 3)
    assert np.array(data["platform_joints"]).shape == (6, 3)
    np.testing.assert_allclose(data["neutral_position"], [0, 0, -1.4])
    np.testing.assert_allclose(data["neutral_lengths"], electric.neutral_lengths)


@pytest.mark.slow
def test_rig_show_text_and_list():
    code, out, _ = run("rig", "show", "hydraulic-6dof")
    assert code == 0 and "hydraulic-6dof" in out and "reachable range" in out
    code, out, _ = run("rig", "show", "rotary-3dof")
    assert code == 0 and "yaw" in out
    code, out, _ = run("rig", "list")
    assert code == 0 and "electric-6dof" in out and "rotary-3dof" in out


@pytest.mark.slow
def test_ik_json_matches_library(electric):
    code, out, _ = run("ik", "--rig", "electric-6dof", "--pose", "0.05,-0.02,-0.1,2,-3,5", "--json")
    assert code == 0
    data = json.loads(out)
    pose = np.array([0.05, -0.02, -0.1, *np.radians([2, -3, 5])])
    np.testing.assert_allclose(data["lengths"], actuator_lengths(electric, pose)[0], rtol=1e-14)
    np.testing.assert_allclose(data["elongations"], np.array(data["lengths"]) - electric.neutral_lengths, atol=1e-14)
    assert data["within_limits"] is True and data["violations"] == []


@pytest.mark.slow
def test_ik_unreachable_pose_exits_non_zero():
    code, out, err = run("ik", "--rig", "electric-6dof", "--pose", "0,0,-0.5,0,0,0")
    assert_one_line_error(code, err, "pose is unreachable: actuator")
    code, out, _ = run("ik", "--rig", "electric-6dof", "--pose", "0,0,-0.5,0,0,0", "--json")
    assert code != 0
    data = json.loads(out)
    assert data["within_limits"] is False and data["violations"][0]["limit"] == "max_length"


@pytest.mark.slow
def test_fk_round_trip_through_cli(electric):
    pose = np.array([0.03, 0.02, -0.05, *np.radians([3, -2, 4])])
    L = actuator_lengths(electric, pose)[0]
    code, out, _ = run("fk", "--rig", "electric-6dof", "--lengths", ",".join(repr(float(x)) for x in L), "--json")
    assert code == 0
    data = json.loads(out)
    got = [data["pose"][k] for k in ("x", "y", "z", "roll", "pitch", "yaw")]
    np.testing.assert_allclose(got, pose, atol=1e-9)
    assert data["iterations"] >= 1


@pytest.mark.slow
def test_fk_text():
    code, out, _ = run("fk", "--lengths", "1.7,1.7,1.7,1.7,1.7,1.7")
    assert code == 0 and "pose" in out and "iterations" in out


@pytest.mark.parametrize(
    "args,pattern",
    [
        (("rig", "show", "no-such-rig"), "no rig preset or file named 'no-such-rig'"),
        (("ik", "--pose", "1,2,3"), "--pose: expected 6 comma-separated finite numbers"),
        (("ik", "--pose", "a,b,c,d,e,f"), "--pose: expected 6"),
        (("ik", "--pose", "0,0,nan,0,0,0"), "--pose: expected 6"),
        (("fk", "--lengths", "1,1,1,1,1,1"), "actuator 1 length 1 m is outside its limits"),
        (("fk", "--lengths", "1.6,1.6,1.6,1.6,1.6"), "--lengths: expected 6"),
        (("ik", "--rig", "rotary-3dof"), "needs a 6-DOF Stewart platform"),
    ],
)
@pytest.mark.slow
def test_errors_are_one_line(args, pattern):
    code, _, err = run(*args)
    assert_one_line_error(code, err, pattern)


@pytest.mark.slow
def test_bad_rig_file(tmp_path):
    path = tmp_path / "rig.toml"
    path.write_text('kind = "stewart"\nname = "x"\n')
    code, _, err = run("rig", "show", str(path))
    assert_one_line_error(code, err, "geometry: missing required field")


@pytest.mark.slow
def test_library_parameters_are_reported_as_flags():
    """The library says `rate_hz`, `source_filter`; the CLI says `--rate`, `--accept-from`."""
    code, _, err = run("drive", "--rate", "5", "--sink", "file:/dev/null")
    assert_one_line_error(code, err, "--rate: must be between 60 and 1000 Hz, got 5")
    code, _, err = run(
        "drive", "--source", "jsbsim:b737-takeoff", "--accept-from", "127.0.0.1", "--sink", "file:/dev/null"
    )
    assert_one_line_error(
        code, err, "--accept-from: accepting datagrams from 127.0.0.1 applies only to network sources"
    )
    code, _, err = run("cue", "--vehicle", "no-such-log.csv", "--out", "/tmp/motionbase-test-unused")
    assert_one_line_error(code, err, "--vehicle: no such file")


@pytest.mark.slow
def test_cue_no_report(tmp_path):
    out = tmp_path / "cue"
    code, _, err = run("cue", "--duration", "5", "--out", str(out), "--no-report")
    assert code == 0, err
    assert (out / "summary.json").is_file() and (out / "cue.parquet").is_file()
    assert not (out / "report.html").exists()


@pytest.mark.slow
def test_cue_cueing_records_the_algorithm(tmp_path):
    from motionbase.cueing.algorithm import describe, load_cueing

    out = tmp_path / "cue"
    args = ("cue", "--duration", "5", "--out", str(out), "--no-report", "--json")
    code, stdout, err = run(*args, "--cueing", "classical:hexapod-typical")
    assert code == 0, err
    summary = json.loads((out / "summary.json").read_text())
    expected = json.loads(json.dumps(describe(load_cueing("classical:hexapod-typical"))))
    assert summary["cueing"] == expected and summary["washout"] == "hexapod-typical"
    assert json.loads(stdout)["cueing"]["algorithm"] == "classical"
    # --washout P is --cueing classical:P: the same run (replacing the first needs --force).
    code, stdout, err = run(*args, "--washout", "hexapod-typical", "--force")
    assert code == 0, err
    assert json.loads(stdout)["cueing"] == expected


@pytest.mark.parametrize(
    "args,pattern",
    [
        (("--cueing", "classical", "--washout", "paper-000"), "--cueing: give --cueing or --washout, not both"),
        (("--cueing", "lq"), "--cueing: unknown algorithm 'lq' (known: classical, optimal, mpc)"),
        (("--cueing", "classical:no-such"), "--cueing: unknown classical preset 'no-such'"),
        (("--washout", "no-such"), "--washout: unknown classical preset 'no-such'"),
    ],
)
@pytest.mark.slow
def test_cueing_errors_are_one_line(tmp_path, args, pattern):
    for command in ("cue", "demo"):
        code, _, err = run(command, "--out", str(tmp_path / command), *args)
        assert_one_line_error(code, err, pattern)
    code, _, err = run("drive", "--sink", f"file:{tmp_path / 'drive.csv'}", *args)
    assert_one_line_error(code, err, pattern)


@pytest.mark.slow
def test_drive_stats_record_the_cueing(tmp_path):
    stats = tmp_path / "stats.json"
    code, _, err = run(
        "drive",
        "--source",
        "jsbsim:b737-takeoff",
        "--cueing",
        "classical:hexapod-typical",
        "--sink",
        f"file:{tmp_path / 'drive.csv'}",
        "--rate",
        "100",
        "--duration",
        "1",
        "--stats",
        str(stats),
    )
    assert code == 0, err
    data = json.loads(stats.read_text())
    assert data["cueing"]["algorithm"] == "classical" and data["cueing"]["name"] == "hexapod-typical"
    assert data["washout"] == "hexapod-typical" and "parameters" in data["cueing"]
