"""Every file a ``nip-twin`` sub-command writes survives a failed write with nothing partial
left (issue 23 items 7, 8; nip_twin/atomic.py).

Each case runs the command in a fresh interpreter under a file-size limit
(``RLIMIT_FSIZE``; SIGXFSZ ignored, as Python does, so the write fails with EFBIG rather than
killing the process), or writes to an unwritable path (/proc): the command must exit 2 with
one line naming the output, and the output folder must hold exactly what it held before (no
truncated file, no temporary name). The same commands without the limit write their outputs
(the figures' content: tests/test_cli.py, tests/test_cli_figures.py).
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
STABLE = ROOT / "bags" / "stable_490mpm_1mm"

_LIMITED = """
import resource, signal, sys
sys.path.insert(0, {root!r})
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
limit = {limit!r}
if limit:
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
from nip_twin.cli import main
sys.exit(main({argv!r}))
"""


def _run(argv, cwd, limit=None):
    code = _LIMITED.format(root=str(ROOT), argv=[str(a) for a in argv], limit=limit)
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=cwd, timeout=300)


def _listing(folder: Path):
    return sorted((str(p.relative_to(folder)), p.stat().st_size if p.is_file() else -1) for p in folder.rglob("*"))


def _assert_refused_cleanly(r, folder, before, name):
    assert r.returncode == 2, (r.returncode, r.stderr[-2000:])
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr[-2000:]
    assert "cannot write" in lines[0] and name in lines[0] and "nothing was written" in lines[0], lines[0]
    assert _listing(folder) == before, "a partial or temporary file was left"


# (argv with {tmp}, the output's name in the message, file-size limit in bytes)
CASES = {
    "simulate npz": (["simulate", "--duration-s", "5", "--out", "{tmp}/big.npz"], "big.npz", 50 * 512),
    "simulate csv": (["simulate", "--duration-s", "5", "--out", "{tmp}/big.csv"], "big.csv", 50 * 512),
    "chart png": (["chart", "--n", "3", "--out", "{tmp}/c.png"], "c.png", 2000),
    "orbits plot": (["orbits", "--speed-mpm", "480", "--hold", "penetration", "--near-mm", "1.03",
                     "--range-mm", "1.0", "1.06", "--points", "3", "--harmonics", "8", "--plot", "{tmp}/o.png"],
                    "o.png", 2000),
    "bifurcation png": (["bifurcation", "--n", "2", "--duration-s", "0.2", "--out", "{tmp}/b.png"], "b.png", 2000),
    "report folder": (["report", "--n", "2", "--n-chart", "2", "--duration-s", "0.2", "--out", "{tmp}/rep"],
                      "rep", 2000),
    "bag recover": (["bag", "recover", str(STABLE), "{tmp}/rec"], "rec", 100_000),
}


@pytest.mark.parametrize("case", list(CASES))
def test_failed_write_leaves_nothing(case, tmp_path):
    argv, name, limit = CASES[case]
    (tmp_path / "keep.txt").write_text("already here")
    before = _listing(tmp_path)
    r = _run([a.replace("{tmp}", str(tmp_path)) for a in argv], tmp_path, limit=limit)
    _assert_refused_cleanly(r, tmp_path, before, name)


def test_unwritable_path_is_one_line():
    """/proc accepts no new file: one line, exit 2 (was a FileNotFoundError traceback)."""
    r = _run(["simulate", "--duration-s", "0.1", "--out", "/proc/x.npz"], "/")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "/proc/x.npz" in r.stderr and "Traceback" not in r.stderr


def test_report_into_an_existing_folder_keeps_its_files_on_failure(tmp_path):
    out = tmp_path / "rep"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    before = _listing(tmp_path)
    r = _run(["report", "--n", "2", "--n-chart", "2", "--duration-s", "0.2", "--out", out], tmp_path, limit=2000)
    _assert_refused_cleanly(r, tmp_path, before, "rep")


def _empty_bag(path):
    from bag_helpers import write_bag

    write_bag(path, n=0)


def test_recover_of_a_bag_without_messages_is_an_error_and_leaves_nothing(tmp_path):
    """`bag recover` of a bag with no message (and of a bare .mcap with none): exit 2, no
    destination folder (a retry is not then refused as "exists already")."""
    sys.path.insert(0, str(ROOT / "tests" / "bags"))
    src = tmp_path / "empty"
    _empty_bag(src)
    for source in (src, next(src.glob("*.mcap"))):
        before = _listing(tmp_path)
        r = _run(["bag", "recover", source, tmp_path / "rec_empty"], tmp_path)
        assert r.returncode == 2 and "no readable message" in r.stderr, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
        assert _listing(tmp_path) == before


def test_recover_into_the_source_is_refused(tmp_path):
    src = tmp_path / "b"
    shutil.copytree(STABLE, src)
    before = _listing(tmp_path)
    for dst in (src, src / "inner"):
        r = _run(["bag", "recover", src, dst], tmp_path)
        assert r.returncode == 2 and "source" in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert _listing(tmp_path) == before


def test_recover_then_info_is_complete_and_a_cut_bag_is_not(tmp_path):
    """A recovered bag is complete; a bag whose .mcap was cut in half but whose metadata.yaml
    is intact is not (item 4: it was called complete)."""
    r = _run(["bag", "recover", STABLE, tmp_path / "rec"], tmp_path)
    assert r.returncode == 0, r.stderr
    info = json.loads(_run(["bag", "info", tmp_path / "rec", "--json"], tmp_path).stdout)
    assert info["complete"] is True and info["incomplete_because"] == []
    cut = tmp_path / "cut"
    shutil.copytree(STABLE, cut)
    mcap = next(cut.glob("*.mcap"))
    with open(mcap, "r+b") as f:
        f.truncate(mcap.stat().st_size // 2)
    r = _run(["bag", "info", cut], tmp_path)
    assert r.returncode == 0 and "INCOMPLETE bag" in r.stdout and "complete bag" not in r.stdout, r.stdout
    assert "metadata.yaml states 7491" in r.stdout
    info = json.loads(_run(["bag", "info", cut, "--json"], tmp_path).stdout)
    assert info["complete"] is False
