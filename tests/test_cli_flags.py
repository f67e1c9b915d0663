"""Every flag either changes the result or is refused (issue 23 item 2): the combinations a
command would have silently ignored exit 2 with one line naming the flags, before any work.
In-process (nip_twin.cli.main)."""

from __future__ import annotations

from pathlib import Path

import pytest

from nip_twin import cli

STABLE = Path(__file__).resolve().parents[1] / "bags" / "stable_490mpm_1mm"

# (argv, words the one-line refusal must contain)
REFUSED = {
    "set and its flag": (["params", "--set", "speed_mpm=500", "--speed-mpm", "480"], ["--set speed_mpm", "--speed-mpm"]),
    "set hold and --hold": (["params", "--set", "hold=load", "--hold", "penetration"], ["--set hold", "--hold"]),
    "orbits near-mpm outside range": (["orbits", "--near-mpm", "502", "--range-mpm", "600", "700"],
                                      ["--near-mpm 502", "--range-mpm 600 700"]),
    "orbits near-mpm with speed": (["orbits", "--near-mpm", "502", "--speed-mpm", "480"], ["--near-mpm", "--speed-mpm"]),
    "orbits near-mm with thickness": (["orbits", "--near-mm", "1.03", "--thickness-mm", "1.2"],
                                      ["--near-mm", "--thickness-mm"]),
    "normal-form near-mm with thickness": (["normal-form", "--near-mm", "1.03", "--thickness-mm", "2"],
                                           ["--thickness-mm", "--near-mm"]),
    "normal-form range with thickness": (["normal-form", "--range-mm", "0.9", "1.1", "--thickness-mm", "2"],
                                         ["--thickness-mm", "--range-mm"]),
    "check-normal-form thickness": (["check-normal-form", "--near-mm", "1.03", "--thickness-mm", "2"],
                                    ["--thickness-mm"]),
    "chart fit-samples without fit": (["chart", "--out", "{tmp}/c.png", "--fit-samples", "10"],
                                      ["--fit-samples", "--fit"]),
    "x2 without x1": (["replay", str(STABLE), "--x2", "/roll2/pos:data"], ["--x2", "--x1"]),
    "unit without a signal": (["replay", str(STABLE), "--unit", "mm"], ["--unit", "--signal"]),
    "no damping at all": (["stability", "--set", "damping1_Ns_per_m=0", "--set", "damping2_Ns_per_m=0",
                           "--set", "nip_damping_Ns_per_m=0"], ["damping1_Ns_per_m", "> 0"]),
}


@pytest.mark.parametrize("case", list(REFUSED))
def test_ignored_flag_is_refused(case, tmp_path, capsys):
    argv, words = REFUSED[case]
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    try:
        rc = cli.main(argv)
    except SystemExit as exc:
        rc = exc.code
    out, err = capsys.readouterr()
    assert rc == 2 and out == "", (rc, out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    for w in words:
        assert w in lines[0], (w, lines[0])
    assert list(tmp_path.iterdir()) == []


def test_a_flag_that_is_used_changes_the_result(capsys):
    cli.main(["params", "--json"])
    base = capsys.readouterr().out
    cli.main(["params", "--json", "--speed-mpm", "480"])
    assert capsys.readouterr().out != base


def test_whole_number_in_a_parameter_file_is_read_and_warned_of(tmp_path, capsys):
    """`speed_mpm: 480` (not 480.0): nip-twin reads 480 and says that the nodes (rclpy) refuse
    an integer for a double parameter (README), so the same file does not fail later."""
    f = tmp_path / "p.yaml"
    f.write_text("/**:\n  ros__parameters:\n    speed_mpm: 480\n    thickness_mm: 1.0\n")
    assert cli.main(["params", "--config", str(f), "--json"]) == 0
    out, err = capsys.readouterr()
    assert '"speed_mpm": 480' in out
    assert "speed_mpm is written as a whole number" in err and "thickness_mm" not in err
