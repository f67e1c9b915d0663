"""The commands and Python snippets of README.md and docs/*.md, as a reader would use them.

* Each doc's ``nip-twin ...`` lines run in order in one scratch folder (a later line uses what
  an earlier one wrote). Each parses with the real argument parser (flags,
  choices, ranges, input files); a synopsis line (placeholders in CAPITALS or ``[...]``)
  names only existing sub-commands and flags. Lines whose sub-command is cheap also run,
  in a scratch folder that holds the repository's ``bags/`` and ``config/``, and exit 0.
  They run in this process (``nip_twin.cli.main(argv)``, output captured: one interpreter
  start-up of ~1.4 s a line saved); two checks run ``python -m nip_twin.cli`` as a real
  process and compare it with the in-process run (output, exit status, error line).
* Every ``python docs/scripts/X.py ...`` line names an existing script whose ``--help``
  lists each flag the line uses.
* Every ``python`` block runs as written (a block right after a line ``<!-- illustration -->``
  is only compiled: an API listing with placeholders).
* Where a doc shows what a command prints (a ``text`` block, :data:`SHOWN`), the command runs
  and prints it: each shown line is a printed line, in order, the same text with every number
  within one unit of its last shown digit (``...`` stands for what the doc leaves out; the
  measurement's own time is the machine's); docs/monitor.md's prediction table against
  ``nip-twin predict --json`` likewise.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from nip_twin import cli

REPO = Path(__file__).resolve().parents[1]
DOCS = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
#: Sub-commands whose documented lines take minutes (a report, simulated bifurcation
#: diagrams): parsed, not run. Everything else documented runs here.
SLOW = {"report", "bifurcation", "check-normal-form"}


def _blocks():
    for doc in DOCS:
        text = doc.read_text()
        for m in re.finditer(r"^```(\w*)\n(.*?)^```", text, re.S | re.M):
            before = text[:m.start()].rstrip().splitlines()[-1:] or [""]
            yield doc, m.group(1), m.group(2), before[0].strip() == "<!-- illustration -->"


def _commands(doc):
    """The ``nip-twin ...`` and ``python docs/scripts/...`` lines of a doc's bash blocks, in order."""
    text = doc.read_text()
    for m in re.finditer(r"^```(\w*)\n(.*?)^```", text, re.S | re.M):
        if m.group(1) not in ("bash", "sh", ""):
            continue
        for line in m.group(2).splitlines():
            code = line.split("  #")[0].split(" # ")[0].strip()
            if code.startswith(("nip-twin ", "python docs/scripts/")):
                yield code


#: Scripts whose documented lines are cheap and make what later lines use: run, not only
#: checked against their --help.
RUN_SCRIPTS = {"make_plant_recordings.py"}
DOCS_WITH_COMMANDS = [d for d in DOCS if any(True for _ in _commands(d))]


def _synopsis(words) -> bool:
    return any(w.startswith("[") or w.endswith("]") or (w.isupper() and len(w) > 1) or "|" in w or w == "..."
               for w in words)


def _subparser(words):
    ap = cli.build_parser()
    sp, used = ap, 0
    while True:
        subs = [a for a in sp._actions if a.__class__.__name__ == "_SubParsersAction"]
        if not subs or used >= len(words) or words[used] not in subs[0].choices:
            return sp, used
        sp = subs[0].choices[words[used]]
        used += 1


@pytest.fixture
def scratch(tmp_path, monkeypatch):
    """A working folder as a reader has it: the repository's bags/ and config/, and a
    killed recording (runs/killed: an MCAP without metadata) for the recover example."""
    monkeypatch.setenv("MPLBACKEND", "Agg")
    for name in ("bags", "config"):
        (tmp_path / name).symlink_to(REPO / name)
    killed = tmp_path / "runs" / "killed"
    killed.mkdir(parents=True)
    shutil.copy(next((REPO / "bags" / "stable_490mpm_1mm").glob("*.mcap")), killed / "k.mcap")
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _run_nip_twin(line):
    words = shlex.split(line)[1:]
    sp, used = _subparser(words)
    assert used > 0, f"{line}: no such sub-command"
    if _synopsis(words):
        known = {o for a in sp._actions for o in a.option_strings}
        flags = {w.strip("[]").split("=")[0] for w in words[used:] if w.strip("[]").startswith("--")}
        assert flags <= known, f"{line}: unknown flag(s) {sorted(flags - known)}"
        return
    try:
        args = cli.build_parser().parse_args(words)
    except SystemExit as exc:                                  # a bad flag or value
        raise AssertionError(f"{line}: refused by the parser (exit {exc.code})") from None
    assert args.func is not None
    if words[0] in SLOW:
        return
    rc, _out, err = _run_in_process(words)
    assert rc == 0, f"{line}\n{err}"


def _run_in_process(words) -> tuple[int, str, str]:
    """``nip-twin WORDS`` as ``nip_twin.cli.main(WORDS)`` here -> (exit status, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = cli.main(words)
        except SystemExit as exc:                      # the parser's exit (2) or a sys.exit
            rc = exc.code
        finally:
            if "matplotlib.pyplot" in sys.modules:     # figures do not pile up over the lines
                sys.modules["matplotlib.pyplot"].close("all")
    return rc, out.getvalue(), err.getvalue()


def _process_env() -> dict:
    """The environment of a real process: this tree's nip_twin first (as in this process)."""
    return {**os.environ, "MPLBACKEND": "Agg",
            "PYTHONPATH": os.pathsep.join(filter(None, [str(REPO), os.environ.get("PYTHONPATH")]))}


def _run_process(words) -> subprocess.CompletedProcess:
    """``python -m nip_twin.cli WORDS``: a real process."""
    return subprocess.run([sys.executable, "-m", "nip_twin.cli", *words], capture_output=True, text=True,
                          timeout=600, env=_process_env())


@pytest.mark.parametrize("words", [["params", "--json"], ["simulate", "--duration-s", "-1", "--out", "x.npz"]],
                         ids=["params", "bad-value"])
def test_in_process_run_is_the_real_command(words, scratch):
    """What the in-process runs above stand for: the same output, exit status and error line
    as ``nip-twin`` in its own process (a good line, and a bad value refused with status 2)."""
    rc, out, err = _run_in_process(words)
    r = _run_process(words)
    assert (rc, out) == (r.returncode, r.stdout), (err, r.stderr)
    assert err.strip().splitlines()[-1:] == r.stderr.strip().splitlines()[-1:]
    assert rc == (0 if words[0] == "params" else 2) and (out if rc == 0 else err)


def _run_script(line):
    words = shlex.split(line)
    script = REPO / words[1]
    assert script.is_file(), f"{line}: no script {words[1]}"
    r = subprocess.run([sys.executable, str(script), "--help"], capture_output=True, text=True, timeout=120,
                       env=_process_env())
    assert r.returncode == 0, r.stderr
    for w in words[2:]:
        flag = w.strip("[]").split("=")[0]
        if flag.startswith("--"):
            assert flag in r.stdout, f"{line}: {script.name} --help does not list {flag}"
    if script.name in RUN_SCRIPTS:
        r = subprocess.run([sys.executable, str(script), *words[2:]], capture_output=True, text=True, timeout=600,
                           env=_process_env())
        assert r.returncode == 0, f"{line}\n{r.stderr}"


@pytest.mark.parametrize("doc", DOCS_WITH_COMMANDS, ids=lambda d: d.name)
def test_documented_command_lines(doc, scratch):
    """Each doc's lines in order, in one folder (a later line uses what an earlier one wrote)."""
    for line in _commands(doc):
        (_run_script if line.startswith("python ") else _run_nip_twin)(line)


PY_BLOCKS = [pytest.param(body, illustration, id=f"{doc.name}:{i}")
             for i, (doc, lang, body, illustration) in enumerate(_blocks()) if lang == "python"]


@pytest.mark.parametrize("body,illustration", PY_BLOCKS)
def test_documented_python_block(body, illustration, scratch, made):
    code = compile(body, "<doc block>", "exec")
    maker = next((m for *_, m in SHOWN if m in body), None)
    if maker:                     # the input of a shown output: run once, in the folder it is used in
        made("doc", maker)
    elif not illustration:
        exec(code, {"__name__": "__doc_block__"})


def test_the_docs_have_commands_to_check():
    """The collection itself works: the README's lines are found."""
    lines = list(_commands(REPO / "README.md"))
    assert any(x.startswith("nip-twin replay bags/") for x in lines) and len(lines) > 10


# ---------------------------------------------------------------- shown outputs
#: (doc, first line of the text block that shows the output, the doc's command line it shows
#: (its first words), what the doc's placeholder stands for, the python block that makes the
#: input (a string it contains)).
SHOWN = [
    ("bags.md", "runs/rig: 6 topic(s)", "nip-twin inspect RIG", {"RIG": "runs/rig"}, 'write_plant_recording("runs/rig"'),
    ("bags.md", "recording runs/rig:", "nip-twin replay RIG --x1 /plant/nip/displacement:vector.x", {"RIG": "runs/rig"},
     'write_plant_recording("runs/rig"'),
]
NUMBER = r"[-+−]?\d+(?:\.\d+)?(?:e[-+]?\d+)?"
#: Shown lines of a time the machine sets (not compared).
MACHINE_TIME = ("measurement: ",)


def _shown_block(doc: Path, first_line: str) -> list[str]:
    for m in re.finditer(r"^```text\n(.*?)^```", doc.read_text(), re.S | re.M):
        if m.group(1).startswith(first_line):
            return m.group(1).rstrip("\n").splitlines()
    raise AssertionError(f"{doc.name}: no text block starting {first_line!r}")


def _line_pattern(shown: str):
    """(regex of the shown line with its numbers as groups and ``...`` as anything, the numbers)."""
    parts, numbers = [], []
    for k, piece in enumerate(shown.split("...")):
        if k:
            parts.append(".*?")
        pos = 0
        for m in re.finditer(NUMBER, piece):
            parts += [re.escape(piece[pos:m.start()]), f"({NUMBER})"]
            numbers.append(m.group(0))
            pos = m.end()
        parts.append(re.escape(piece[pos:]))
    return re.compile("".join(parts)), numbers


def _float(text: str) -> float:
    return float(text.replace("−", "-"))


def _within_rounding(shown: str, printed: str) -> bool:
    """``printed`` within one unit of the last digit of ``shown`` (both are rounded)."""
    mantissa, _, exponent = shown.lower().partition("e")
    decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
    unit = 10.0 ** (-decimals + (int(exponent) if exponent else 0))
    return abs(_float(shown) - _float(printed)) <= unit * (1 + 1e-9)


def shown_output_problems(shown_lines, printed: str) -> list[str]:
    """What of the shown lines the printed output does not hold (empty: it holds them all)."""
    lines = printed.splitlines()
    problems, at = [], 0
    for shown in shown_lines:
        if shown.startswith(MACHINE_TIME) or shown.strip() == "...":     # "..." alone: lines left out
            continue
        pattern, numbers = _line_pattern(shown.rstrip())
        same_text = [i for i in range(at, len(lines)) if pattern.fullmatch(lines[i].rstrip())]
        ok = [i for i in same_text
              if all(_within_rounding(a, b) for a, b in zip(numbers, pattern.fullmatch(lines[i].rstrip()).groups()))]
        if ok:
            at = ok[0] + 1
        else:
            near = lines[same_text[0]] if same_text else "no printed line of that text (after the previous match)"
            problems.append(f"shown:   {shown}\nprinted: {near}")
    return problems


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """A scratch folder per input-making python block, the block run there once."""
    folders = {}

    def make(doc, maker):
        if maker not in folders:
            folder = tmp_path_factory.mktemp("shown")
            body = next(b for _, lang, b, _ in _blocks() if lang == "python" and maker in b)
            cwd = os.getcwd()
            os.chdir(folder)
            try:
                exec(compile(body, f"<{doc} block>", "exec"), {"__name__": "__doc_block__"})
            finally:
                os.chdir(cwd)
            folders[maker] = folder
        return folders[maker]

    return make


@pytest.mark.parametrize("doc,first,command,placeholders,maker", SHOWN, ids=[f"{d}:{c[:24]}" for d, _, c, *_ in SHOWN])
def test_shown_output_is_what_the_command_prints(doc, first, command, placeholders, maker, made, monkeypatch):
    path = REPO / "docs" / doc
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.chdir(made(doc, maker))
    line = next(x for x in _commands(path) if x.startswith(command))
    words, optional = [], False
    for w in shlex.split(line)[1:]:          # the placeholders filled in, the [optional] groups left out
        optional = optional or w.startswith("[")
        if not optional:
            words.append(placeholders.get(w, w))
        optional = optional and not w.endswith("]")
    rc, out, err = _run_in_process(words)
    assert rc == 0, err
    problems = shown_output_problems(_shown_block(path, first), out)
    assert not problems, f"{doc}: {' '.join(words)}\n" + "\n".join(problems)


#: docs/monitor.md's prediction table ("(`nip-twin predict --speed-mpm 480|490`)"): a cell's
#: quantities as written -> what the command's --json gives, in the cell's units.
PREDICT_TABLE = "| default parameters, 1.0 mm | equilibrium |"
CELL_QUANTITIES = {
    r"of the ({n}) mm branch": lambda o: o["crossing_m"] * 1e3,
    r"x1 ({n}) µm": lambda o: o["amplitude_x1_m"] * 1e6,
    r"x1 − x2 ({n}) µm": lambda o: o["amplitude_y_m"] * 1e6,
    r"force ±({n}) kN": lambda o: o["amplitude_force_N"] * 1e-3,
    r"({n}) Hz": lambda o: o["frequency_Hz"],
    r"\\\|μ\\\|max ({n})": lambda o: o["max_multiplier"],
    r"contact lost ({n}) %": lambda o: o["contact_loss_fraction"] * 100,
}


def _predict_table_rows():
    lines = (REPO / "docs" / "monitor.md").read_text().splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.strip().startswith(PREDICT_TABLE))
    assert "nip-twin predict --speed-mpm 480|490" in " ".join(lines[start:start + 6])
    rows = []
    for ln in lines[start + 2:]:
        if not ln.strip().startswith("|"):
            return rows
        rows.append([c.strip() for c in re.split(r"(?<!\\)\|", ln.strip().strip("|"))])
    return rows


def _cell_problems(cell: str, orbit: dict) -> list[str]:
    found, problems = 0, []
    for pattern, value in CELL_QUANTITIES.items():
        for m in re.finditer(pattern.format(n=NUMBER), cell):
            found += 1
            if not _within_rounding(m.group(1), f"{value(orbit)!r}"):
                problems.append(f"{m.group(0)!r}: the command gives {value(orbit):.6g}")
    if "in contact" in cell and orbit["contact_loss_fraction"] != 0:
        problems.append(f"'in contact': the command gives contact lost {orbit['contact_loss_fraction']:.3g}")
    return problems if found >= 4 else problems + [f"{cell!r}: too few quantities read ({found})"]


@pytest.mark.parametrize("row", _predict_table_rows(), ids=lambda r: r[0].split()[0])
def test_the_prediction_table_is_what_predict_prints(row, scratch):
    """docs/monitor.md's table of the two default points against ``nip-twin predict
    --speed-mpm V --json``: Re λ, and per orbit its crossing, amplitudes, frequency, largest
    multiplier and contact loss, each within one unit of its last written digit."""
    import json

    speed = float(row[0].split()[0])
    rc, out, err = _run_in_process(["predict", "--speed-mpm", f"{speed:g}", "--json"])
    assert rc == 0, err
    d = json.loads(out)
    re_lambda = re.search(f"Re λ ({NUMBER})", row[1]).group(1)
    problems = [] if _within_rounding(re_lambda, f"{d['growth_rate_per_s']!r}") else [f"Re λ {re_lambda}: {d['growth_rate_per_s']}"]
    by_crossing = {round(o["crossing_m"] * 1e3, 4): o for o in d["orbits"]}
    cycle = by_crossing[round(d["cycle_crossing_m"] * 1e3, 4)]
    problems += _cell_problems(row[2], cycle)
    if row[3] == "the same":
        assert d["stable_cycle_amplitude_x1_m"] == d["cycle_amplitude_x1_m"]
    else:
        problems += _cell_problems(row[3], by_crossing[round(d["stable_cycle_crossing_m"] * 1e3, 4)])
    assert not problems, f"docs/monitor.md, {speed:g} m/min: " + "; ".join(problems)


@pytest.mark.parametrize("printed,ok", [
    ("a 1.23 µm, 5 s\nb 7", True), ("a 1.24 µm, 5 s\nb 7", True), ("a 1.25 µm, 5 s\nb 7", False),
    ("a 1.23 mm, 5 s\nb 7", False), ("b 7\na 1.23 µm, 5 s", False), ("a 1.23 µm, 7 s\nb 7", False)])
def test_the_shown_output_check_can_fail(printed, ok):
    assert (not shown_output_problems(["a 1.23 µm, 5 s", "    ...", "b 7"], printed)) is ok
