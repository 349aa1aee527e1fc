"""The simulate/validate/schema commands: output contract, refusal to overwrite, and bad input
(short message naming the problem, exit code 2, never a traceback).

Most commands run in this process (``run_cli``: the entry point's own exit-code mapping); a few run
the real entry point in a subprocess (``run_process``): the default scenario's contract, a usage
error, a bad file and a flight that fails, so exit codes 0, 2 and 1 are checked across the process boundary."""

import json

import pandas as pd
import pytest
import yaml
from conftest import reference_drop, run_cli, run_process, write_yaml

TRAJ = ["time_s", "north_m", "east_m", "altitude_m", "v_north_mps", "v_east_mps", "v_up_mps", "airspeed_mps", "mach",
        "qbar_pa", "alpha_deg", "pitch_deg", "yaw_deg", "roll_deg", "mass_kg", "force_n", "accel_axial_mps2", "accel_mps2",
        "stage", "mark"]


def test_simulate_default_scenario_contract(tmp_path):
    out = tmp_path / "run"
    r = run_process("simulate", "--out", out, "--plots")
    assert r.returncode == 0, r.stderr
    df = pd.read_parquet(out / "trajectory.parquet")
    assert list(df.columns) == TRAJ
    s = json.loads((out / "summary.json").read_text())
    assert set(s["landing"]) >= {"time_s", "north_m", "east_m", "speed_mps"}
    assert [e["name"] for e in s["events"]] == ["guide_deploy", "test_eject", "separation", "main_deploy", "main_disreef"]
    for e in s["events"]:
        assert set(e) >= {"name", "time_s", "altitude_m", "qbar_pa", "alpha_deg", "impulse_ns"}
    assert s["max_qbar_pa"] > 0 and s["peak_force_n"] > 0
    # the last trajectory row is the landing
    assert df["altitude_m"].iloc[-1] == pytest.approx(0.0, abs=1e-3)
    assert df["time_s"].iloc[-1] == pytest.approx(s["landing"]["time_s"])
    for png in ("trajectory_3d.png", "height.png", "speed.png", "pitch.png", "flight_path.png", "force.png"):
        assert (out / png).stat().st_size > 1000
    # refuses to overwrite results, leaves them intact
    before = (out / "summary.json").read_bytes()
    r2 = run_cli("simulate", "--out", out)
    assert r2.returncode == 2 and "--overwrite" in r2.stderr
    assert (out / "summary.json").read_bytes() == before
    assert run_cli("simulate", "--out", out, "--overwrite").returncode == 0


def test_set_overrides_and_latlon(tmp_path):
    scen = write_yaml(tmp_path / "s.yaml", reference_drop(**{"release.latitude_deg": 45.0, "release.longitude_deg": 7.0}))
    r = run_cli("simulate", scen, "--out", tmp_path / "o", "--set", "parachutes.main.cd=0.4",
                "--set", "environment.wind={model: constant, speed_mps: 5, from_deg: 0}")
    assert r.returncode == 0, r.stderr
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    r0 = run_cli("simulate", scen, "--out", tmp_path / "o0")
    assert r0.returncode == 0, r0.stderr
    s0 = json.loads((tmp_path / "o0" / "summary.json").read_text())
    assert s["landing"]["time_s"] < s0["landing"]["time_s"]  # half the drag area: faster fall
    assert s["landing"]["north_m"] < -100  # blown south
    assert s["landing"]["latitude_deg"] < 45.0


BAD = [
    ("typo", lambda d: d["vehicle"].update({"mas_kg": 5}), ["vehicle.mas_kg", "did you mean 'mass_kg'"]),
    ("type", lambda d: d["vehicle"].update({"mass_kg": "heavy"}), ["vehicle.mass_kg"]),
    ("nonpositive", lambda d: d["vehicle"].update({"mass_kg": -3}), ["vehicle.mass_kg", "greater than 0"]),
    ("area", lambda d: d["parachutes"][0].update({"area_m2": 0}), ["parachutes.main.area_m2"]),
    ("nan", lambda d: d["release"].update({"altitude_m": float("nan")}), ["release.altitude_m"]),
    ("unknown chute", lambda d: d["sequence"][0].update({"deploy": ["mian"]}), ["unknown parachute 'mian'"]),
    ("cycle", lambda d: d.update({"sequence": [
        {"name": "a", "when": {"after": {"event": "b", "delay_s": 1}}, "deploy": ["main"]},
        {"name": "b", "when": {"after": {"event": "a", "delay_s": 1}}}]}), ["cycle"]),
    ("two triggers", lambda d: d["sequence"][0].update({"when": {"time_s": 0, "altitude_m": 10}}), ["exactly one trigger"]),
    ("wind model", lambda d: d["environment"].update({"wind": {"model": "breeze"}}), ["environment.wind"]),
]


@pytest.mark.parametrize("name, mutate, needles", BAD, ids=[b[0] for b in BAD])
def test_bad_scenarios_exit_2_with_a_named_message(tmp_path, name, mutate, needles):
    data = reference_drop()
    mutate(data)
    text = yaml.safe_dump(data).replace(".nan", ".nan")
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    for cmd in (["validate", path], ["simulate", path, "--out", tmp_path / "o"]):
        r = run_cli(*cmd)
        assert r.returncode == 2, (cmd, r.stdout, r.stderr)
        assert "Traceback" not in r.stderr
        for needle in needles:
            assert needle in r.stderr, (needle, r.stderr)
    assert not (tmp_path / "o" / "summary.json").exists()


def test_yaml_syntax_error_names_the_line(tmp_path):
    p = tmp_path / "broken.yaml"
    p.write_text("name: x\nvehicle:\n  mass_kg: 10\n  inertia_kgm2: [1, 2\nrelease: {}\n")
    r = run_process("validate", p)
    assert r.returncode == 2 and "line" in r.stderr and "Traceback" not in r.stderr


def test_yaml_tag_that_would_run_code_is_refused(tmp_path):
    p = tmp_path / "evil.yaml"
    p.write_text("name: !!python/object/apply:os.system ['touch pwned']\n")
    r = run_cli("validate", p, cwd=tmp_path)
    assert r.returncode == 2 and "tag not allowed" in r.stderr
    assert not (tmp_path / "pwned").exists()


def test_missing_file_and_bad_set(tmp_path):
    r = run_cli("simulate", tmp_path / "nope.yaml", "--out", tmp_path / "o")
    assert r.returncode == 2 and "nope.yaml" in r.stderr and "not found" in r.stderr
    r = run_cli("simulate", "--out", tmp_path / "o", "--set", "parachutes.mian.cd=0.5")
    assert r.returncode == 2 and "did you mean 'main'" in r.stderr
    r = run_cli("simulate", "--out", tmp_path / "o", "--set", "vehicle.mass_kg")
    assert r.returncode == 2 and "PATH=VALUE" in r.stderr


def test_missing_table_file(tmp_path):
    data = reference_drop()
    data["environment"]["wind"] = {"model": "table", "file": "wind.csv"}
    p = write_yaml(tmp_path / "s.yaml", data)
    r = run_cli("validate", p)
    assert r.returncode == 2 and "wind.csv" in r.stderr
    (tmp_path / "wind.csv").write_text("altitude_m,east_mps\n0,1\n1000,2\n")
    r = run_cli("validate", p)
    assert r.returncode == 2 and "north_mps" in r.stderr


def test_schema_and_params(tmp_path):
    r = run_cli("schema")
    assert r.returncode == 0
    sch = json.loads(r.stdout)
    assert {"vehicle", "release", "parachutes", "sequence"} <= set(sch["properties"])
    r = run_cli("params")
    assert "parachutes.test.cd = 0.7616" in r.stdout
    assert "sequence.test_eject.when.dynamic_pressure_pa = 750" in r.stdout


def test_flight_that_does_not_land_exits_1_with_its_reason(tmp_path):
    scen = write_yaml(tmp_path / "s.yaml", reference_drop(**{"solver.max_steps": 20}))
    r = run_process("simulate", scen, "--out", tmp_path / "o")
    assert r.returncode == 1 and "step cap" in r.stderr
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["status"] == "failed" and "step cap" in s["reason"]


@pytest.mark.parametrize("args", [["bogus"], ["simulate", "--bogus"], ["montecarlo", "-n", "abc", "--out", "x"]])
def test_usage_errors_exit_2_with_clicks_message(args, tmp_path):
    r = run_process(*args, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert "Error:" in r.stderr and "internal error" not in r.stderr and "Traceback" not in r.stderr
