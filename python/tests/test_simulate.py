"""simulate() from Python gives the summary and the trajectory `iivs simulate` writes."""

import csv
import json
import pathlib
import subprocess

import numpy as np
import pytest

import iivs
from conftest import ROOT

SECTION5 = ROOT / "scenarios" / "paper_section5.toml"
# Fields that differ between two runs of the same scenario.
VOLATILE = {"wall_seconds"}


def cli_run(iivs_bin, tmp_path, scenario=None, sets=()):
    out = tmp_path / "out"
    cmd = [iivs_bin, "simulate", "--out", str(out), "--no-figures"]
    if scenario is not None:
        cmd.insert(2, str(scenario))
    for s in sets:
        cmd += ["--set", s]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    summary = json.loads((out / "summary.json").read_text())
    with open(out / "trajectory.csv") as f:
        rows = list(csv.reader(f))
    columns = {name: np.array([float(r[j]) for r in rows[1:]]) for j, name in enumerate(rows[0])}
    return summary, columns


def assert_same_run(py, cli, skip=()):
    (summary, trajectory), (cli_summary, cli_columns) = py, cli
    assert set(summary) == set(cli_summary)
    for k in cli_summary:
        if k in VOLATILE or k in skip:
            continue
        assert summary[k] == cli_summary[k], f"summary[{k!r}]: {summary[k]!r} != {cli_summary[k]!r}"
    assert list(trajectory) == list(cli_columns)
    for name, col in cli_columns.items():
        assert trajectory[name].dtype == np.float64
        np.testing.assert_array_equal(trajectory[name], col, err_msg=name)


def test_section5_default_equals_the_cli(iivs_bin, tmp_path):
    """The embedded Section V scenario (200 s): every summary field and every trajectory
    sample as the CLI writes them."""
    py = iivs.simulate()
    assert py[0]["scenario"] == "paper_section5" and py[0]["status"] == "completed"
    assert py[0]["verdict"] == "tracked"
    assert_same_run(py, cli_run(iivs_bin, tmp_path))


def test_scenario_file_with_overrides_equals_cli_set(iivs_bin, tmp_path):
    overrides = {"sim.duration": 20.0, "robot.q0": np.array([0.3, 1.2]), "robust.k_d": [3, 3],
                 "reference.w_r": 0.05}
    py = iivs.simulate(SECTION5, overrides)
    sets = ["sim.duration=20.0", "robot.q0=[0.3, 1.2]", "robust.k_d=[3, 3]", "reference.w_r=0.05"]
    cli = cli_run(iivs_bin, tmp_path, SECTION5, sets)
    assert py[0]["duration"] == 20.0 and py[0]["t_end"] == 20.0
    np.testing.assert_array_equal(py[1]["q1"][0], 0.3)
    assert_same_run(py, cli)
    # The same as a str path, and as TOML text (whose relative URDF path resolves from the
    # working directory, or to the copy built into iivs: the same file by its fingerprint).
    assert_same_run(iivs.simulate(str(SECTION5), overrides), cli)
    text = iivs.simulate(SECTION5.read_text(), overrides)
    assert text[0]["model_files"]["urdf"].endswith("two_link_planar.urdf")
    assert text[0]["model_files"]["urdf_fnv1a64"] == cli[0]["model_files"]["urdf_fnv1a64"]
    assert_same_run(text, cli, skip={"model_files"})


def test_overrides_change_the_run():
    short = iivs.simulate(overrides={"sim.duration": 2.0})[0]
    other = iivs.simulate(overrides={"sim.duration": 2.0, "robot.q0": [0.5, 1.2]})[0]
    assert short["t_end"] == 2.0 and short["rows"] == 201
    assert short["final_ec_norm"] != other["final_ec_norm"]


def test_scenario_errors_carry_the_message(tmp_path):
    with pytest.raises(FileNotFoundError, match="cannot read scenario"):
        iivs.simulate(tmp_path / "missing.toml")
    with pytest.raises(iivs.ScenarioError, match="sim.duration"):
        iivs.simulate(overrides={"sim.duration": -1.0})
    with pytest.raises(iivs.ScenarioError, match="unknown field"):
        iivs.simulate(overrides={"sim.no_such_key": 1})
    with pytest.raises(iivs.ScenarioError, match="robot.active_joints"):
        iivs.simulate(overrides={"robot.active_joints": ["joint1", "no_such_joint"]})
    with pytest.raises(ValueError, match="TOML value"):
        iivs.simulate(overrides={"sim.duration": object()})
    bad = SECTION5.read_text().replace("[robot]", "[robot\n")
    with pytest.raises(iivs.ScenarioError, match="scenario text"):
        iivs.simulate(bad)


def test_ctrl_c_stops_a_long_run():
    """simulate() releases the GIL, yet a Ctrl-C (SIGINT) stops a long run within a fraction of
    a second as KeyboardInterrupt."""
    import os
    import signal
    import threading
    import time

    long_run = {"sim.duration": 2e4, "sim.output_rate": 50.0}  # about 30 s of wall time
    # Python's own Ctrl-C handler, whatever this process inherited: a shell starts background
    # jobs with SIGINT ignored, and Python then installs none.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(0.3, lambda: os.kill(os.getpid(), signal.SIGINT))
    started = time.perf_counter()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt, match="interrupted"):
            iivs.simulate(overrides=long_run)
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    assert time.perf_counter() - started < 3.0
