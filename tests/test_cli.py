"""The nip-twin command line, run as a user runs it (a subprocess of `python -m nip_twin.cli`)."""

import csv
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest


REPO = Path(__file__).resolve().parents[1]
STABLE = REPO / "bags" / "stable_490mpm_1mm"


def run(*args, check=True):
    r = subprocess.run([sys.executable, "-m", "nip_twin.cli", *args], capture_output=True, text=True)
    if check and r.returncode != 0:
        raise AssertionError(r.stderr)
    return r


def test_params_json_has_si_and_derived_keys():
    out = json.loads(run("params", "--json", "--speed-mpm", "510").stdout)
    d = out["derived"]
    assert out["parameters"]["speed_mpm"] == 510.0
    assert d["delay_s"] == pytest.approx(1.728 / 8.5)
    assert d["static_force_N"] == pytest.approx(60_000.0)
    for key in ("nip_mode_frequency_Hz", "nip_stiffness_N_per_m", "nominal_penetration_m",
                "roll1_frequency_Hz", "contact_half_width_m"):
        assert key in d


@pytest.mark.parametrize("fmt", ["npz", "csv"])
def test_simulate_writes_columns(tmp_path, fmt):
    out = tmp_path / f"run.{fmt}"
    r = run("simulate", "--speed-mpm", "480", "--thickness-mm", "1.0", "--duration-s", "0.5", "--out", str(out))
    assert "wrote" in r.stdout
    if fmt == "npz":
        z = np.load(out)
        assert len(z["t_s"]) == 501 and z["x1_m"][0] == 1e-6
        assert np.all(z["force_N"] > 0) and json.loads(str(z["parameters"]))["speed_mpm"] == 480.0
    else:
        rows = list(csv.DictReader(out.open()))
        assert len(rows) == 501 and list(rows[0]) == ["t_s", "x1_m", "x2_m", "v1_mps", "v2_mps", "delta_m",
                                                     "force_N", "contact_lost"]
        assert float(rows[0]["x1_m"]) == 1e-6 and float(rows[-1]["t_s"]) == 0.5


@pytest.mark.parametrize("args,needle", [
    (["params", "--thickness-mm", "-1"], "argument --thickness-mm: -1 is out of range: allowed numbers in "
                                         "[0.05, 50] mm"),
    (["params", "--speed-mpm", "0"], "argument --speed-mpm: 0 is out of range: allowed numbers in [10, 3000]"),
    (["params", "--speed-mpm", "nan"], "argument --speed-mpm: nan is not allowed"),
    (["params", "--set", "bogus=1"], "unknown parameter 'bogus'"),
    (["params", "--set", "sped_mpm=480"], "unknown parameter 'sped_mpm': did you mean 'speed_mpm'?"),
    (["simulate", "--duration-s", "-1", "--out", "x.npz"], "argument --duration-s: -1 is out of range"),
    (["simulate", "--duration-s", "1", "--out", "x.txt"], "must end in .npz or .csv"),
    (["simulate", "--duration-s", "1", "--out", "x.npz", "--sample-rate-hz", "3000"],
     "--sample-rate-hz 3000 is not the step rate 1/dt = 10000 Hz divided by a whole number"),
    (["simulate", "--duration-s", "1", "--out", "x.npz", "--dt-s", "0"], "argument --dt-s: 0 is out of range"),
    (["calibration", "--set", "speed_mpm=600"], "--set speed_mpm: this sub-command does not use it"),
    (["stability", "--thickness-mm", "0.05", "--speed-mpm", "480"], None),
    (["normal-form", "--near-mm", "40"], "--near-mm 40: no crossing (Hopf point) in [20, 50] mm"),
])
def test_bad_input_exits_2_with_a_clear_message(tmp_path, args, needle):
    r = run(*args, check=False)
    if needle is None:                  # a valid value that used to be refused
        assert r.returncode == 0, r.stderr
        return
    assert r.returncode == 2 and needle in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
    assert "= -77" not in r.stderr       # no internal iterate in a message


def test_calibration_reproduces_paper_alternation_at_1mm():
    rows = json.loads(run("calibration", "--json").stdout)
    at1 = {round(r["speed_mps"] * 60, 6): r for r in rows if r["thickness_m"] == 1.0e-3}
    assert [at1[v]["stable"] for v in (480, 490, 510, 520, 540)] == [False, True, False, True, False]
    assert all(r["residual"] < 1e-10 for r in rows)
    assert all(abs(at1[v]["frequency_Hz"] - 82.5) < 1.0 for v in at1)


def test_normal_form_json():
    out = json.loads(run("normal-form", "--speed-mpm", "480", "--near-mm", "1.05", "--json").stdout)
    assert out["kind"] == "supercritical"     # the 1.0513 mm crossing (docs/analysis.md)
    assert 1.0e-3 < out["critical_thickness_m"] < 1.1e-3 and 80 < out["chatter_frequency_Hz"] < 85
    assert out["residual"] < 1e-12


def test_stability_json_lists_all_crossings():
    out = json.loads(run("stability", "--speed-mpm", "480", "--range-mm", "0.7", "1.4", "--json").stdout)
    assert out["stable"] is False and out["rightmost_root_real_per_s"] > 0
    assert len(out["thickness_crossings"]) == 6
    assert abs(out["nearest_stable_speed_mps"] - 8.0) < 0.03 * 8.0 and out["nearest_stable_speed_mps"] != 8.0
    assert out["speed_mps"] == 8.0 and "speed_mpm" not in out           # SI only in JSON
    # the rightmost root's frequency, named apart from the nearest crossing's
    assert out["rightmost_root_frequency_Hz"] == pytest.approx(out["rightmost_root_imag_rad_per_s"] / (2 * np.pi))
    assert out["rightmost_root_frequency_Hz"] != out["chatter_frequency_Hz"]
    assert out["speed_search_range_mps"] == pytest.approx([0.85 * 8.0, 1.15 * 8.0])
    text = run("stability", "--speed-mpm", "480").stdout
    last = text.split("stable speed windows")[1].splitlines()[0]
    assert last.endswith("552.0 (search bound)"), last      # the search's end is not a boundary


def test_chart_writes_png_and_json(tmp_path):
    out = tmp_path / "chart.png"
    run("chart", "--out", str(out), "--n", "40")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    data = json.loads(out.with_suffix(".json").read_text())
    counts = np.array(data["unstable_roots"])
    assert counts.shape == (40, 40) and 0.1 < (counts > 0).mean() < 0.9


def test_normal_form_table_lists_every_crossing():
    rows = json.loads(run("normal-form", "--speed-mpm", "480", "--range-mm", "0.9", "1.1", "--json").stdout)
    assert [round(r["critical_thickness_m"] * 1e3, 3) for r in rows] == [0.95, 1.051]
    assert [r["kind"] for r in rows] == ["subcritical", "supercritical"]


def test_predict_prints_the_monitors_prediction():
    out = json.loads(run("predict", "--speed-mpm", "490", "--json").stdout)
    assert out["stable"] is True and out["cycle_kind"] == "subcritical" and out["cycle_extrapolated"] is False
    assert out["cycle_source"] == "orbit" and out["cycle_orbit_stable"] is False
    # Regression values, not an outside reference: the orbits of the project's own harmonic
    # balance as docs/analysis.md ("The monitor's prediction from the orbits") states them from
    # `nip-twin predict --speed-mpm 490 --json`: x1 113.89 µm (threshold orbit of the 1.1171 mm
    # branch) and 132.86 µm (the coexisting stable orbit of the 1.2378 mm branch), printed to
    # 0.01 µm; so within half that last digit. (Their accuracy against simulation: the table
    # there, at 480 m/min, agrees to 1.2e-4 relative.)
    assert abs(out["cycle_amplitude_x1_m"] - 113.89e-6) <= 0.005e-6          # the threshold orbit
    assert abs(out["stable_cycle_amplitude_x1_m"] - 132.86e-6) <= 0.005e-6   # the coexisting stable cycle
    assert [o["stable"] for o in out["orbits"]] == [False, True]
    text = run("predict", "--speed-mpm", "480").stdout.splitlines()
    # the human form: one quantity per line, in the user's units
    assert "cycle kind: supercritical" in [" ".join(t.split()) for t in text]
    assert "linearly stable: no" in [" ".join(t.split()) for t in text]
    assert [" ".join(t.split()) for t in text if t.startswith("speed:")] == ["speed: 480 m/min"]
    assert not any("e-0" in t or "_m:" in t or "{" in t for t in text), text
    r = run("predict", "--speed-mpm", "-5", check=False)
    assert r.returncode == 2 and "argument --speed-mpm: -5 is out of range" in r.stderr


@pytest.mark.skipif(not (STABLE / "metadata.yaml").exists(), reason="sample bags missing")
def test_predict_and_replay_agree_at_the_default_point():
    """`nip-twin predict` and `nip-twin replay` of the 490 m/min sample give one prediction."""
    pred = json.loads(run("predict", "--speed-mpm", "490", "--json").stdout)
    rep = json.loads(run("replay", str(STABLE), "--json").stdout)
    assert rep["predicted_growth_rate_per_s"] == pred["growth_rate_per_s"]
    assert rep["limit_cycle_x1_m"] == pred["cycle_amplitude_x1_m"]
    assert rep["predicted_limit_cycle_amplitude"] == pred["cycle_amplitude_x1_m"] * pred["ratio_y_to_x1"]
    assert rep["limit_cycle_extrapolated"] == pred["cycle_extrapolated"] is False
    assert rep["stable_limit_cycle_amplitude"] == pred["stable_cycle_amplitude_y_m"]
    assert rep["limit_cycle"] == "unstable cycle (threshold)"


@pytest.mark.skipif(not (STABLE / "metadata.yaml").exists(), reason="sample bags missing")
def test_replay_table_and_argument_errors():
    out = run("replay", "--table", str(STABLE)).stdout.splitlines()
    assert out[0].startswith("| bag | signal |") and len(out) == 4
    assert out[2].startswith("| stable_490mpm_1mm | y | 7491 |") and out[3].split("|")[2].strip() == "force"
    r = run("replay", str(STABLE), str(STABLE), check=False)
    assert r.returncode == 2 and "2 recordings given" in r.stderr
    r = run("replay", "--table", str(STABLE), "--json", check=False)
    assert r.returncode == 2 and "--table takes only BAG paths" in r.stderr


@pytest.mark.skipif(not (STABLE / "metadata.yaml").exists(), reason="sample bags missing")
def test_bag_info_and_recover(tmp_path):
    info = json.loads(run("bag", "info", str(STABLE), "--json").stdout)
    assert info["complete"] is True and info["problems"] == []
    assert info["topics"]["/nip/state"]["count"] == 7491
    assert info["topics"]["/nip/operating_point"]["offered_qos"][0]["durability"] == "transient_local"
    text = run("bag", "info", str(STABLE)).stdout
    assert "complete bag" in text and "nip_twin_msgs/msg/NipState" in text and "7491 messages" in text
    # a bag without metadata.yaml (a killed recorder): info says so, recover makes it whole
    killed = tmp_path / "killed"
    killed.mkdir()
    shutil.copy(next(STABLE.glob("*.mcap")), killed / "k.mcap")
    text = run("bag", "info", str(killed)).stdout
    assert "INCOMPLETE" in text and "no metadata.yaml" in text and "nip-twin bag recover" in text
    r = run("bag", "recover", str(killed))
    assert f"into {tmp_path / 'killed-recovered'}" in r.stdout and "no metadata.yaml" in r.stderr
    n = int(r.stdout.split()[1])
    assert n == sum(t["count"] for t in info["topics"].values())
    again = json.loads(run("bag", "info", str(tmp_path / "killed-recovered"), "--json").stdout)
    assert again["complete"] is True and again["topics"]["/nip/state"]["count"] == 7491
    r = run("bag", "recover", str(killed), check=False)     # the destination exists now
    assert r.returncode == 2 and "nip-twin bag recover: error:" in r.stderr and "exists already" in r.stderr
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not a bag")
    r = run("bag", "info", str(bad), check=False)
    assert r.returncode == 2 and "bad.mcap" in r.stderr and "not an MCAP file" in r.stderr
    assert "Traceback" not in r.stderr


def test_orbits_branch_in_thickness_and_in_speed(tmp_path):
    """`nip-twin orbits`: the supercritical branch at 480 m/min is stable and below the normal
    form away from the crossing; the subcritical branch in speed at 1 mm turns at a fold
    (462.30 m/min, docs/analysis.md) and comes back stable."""
    plot = tmp_path / "b.png"
    out = json.loads(run("orbits", "--speed-mpm", "480", "--hold", "penetration", "--near-mm", "1.03",
                         "--range-mm", "0.95", "1.1", "--points", "12", "--json", "--plot", str(plot)).stdout)
    rows = out["points"]
    assert out["hopf_point"]["kind"] == "supercritical" and len(rows) >= 5
    assert all(r["stable"] for r in rows) and out["folds"] == []
    s = [r["thickness_m"] for r in rows]
    a = [r["amplitude_x1_m"] for r in rows]
    assert s == sorted(s, reverse=True) and a == sorted(a)              # grows towards thinner covers
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    sp = json.loads(run("orbits", "--near-mpm", "502", "--range-mpm", "440", "560", "--points", "80",
                        "--json").stdout)
    assert sp["hopf_point"]["kind"] == "subcritical" and not sp["points"][0]["stable"]
    assert len(sp["folds"]) == 1 and abs(sp["folds"][0]["value"] * 60 - 462.30) < 0.02
    assert sp["points"][-1]["stable"] and "Hopf point" in sp["stop_reason"]
    text = run("orbits", "--near-mpm", "502", "--range-mpm", "440", "560", "--points", "80").stdout
    assert "fold at 462.30" in text and "| yes |" in text and "| no |" in text
    r = run("orbits", "--speed-mpm", "480", "--near-mm", "1.05", "--range-mm", "1.1", "1.2", check=False)
    assert r.returncode == 2 and "does not contain the crossing" in r.stderr
