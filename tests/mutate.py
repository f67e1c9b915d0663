"""Mutation testing of the science and measurement modules (issue 26 item 3): ``./dev mutate``.

Runs mutmut (requirements/mutation.txt) on one *group* at a time: a set of source files and
the narrow test selection that should kill their mutants, both declared in setup.cfg's
``[mutate:GROUP]`` sections (shared mutmut options in ``[mutmut]``). Each group gets its own
run directory ``mutants/GROUP/`` (out of git): a setup.cfg written from those sections, links
to the source tree, and mutmut's ``mutants/`` copy in it. Results stay there, so a run that is
stopped resumes where it was; ``--fresh`` starts over.

    ./dev mutate --list                    the groups, their files and tests
    ./dev mutate GROUP [GLOB ...]          run GROUP (only the mutants matching GLOB, e.g.
                                           'nip_twin.signals.x_band*'), then its report
    ./dev mutate GROUP --memory-limit-gb N  a mutant allocating more than N GiB fails (default 4)
    ./dev mutate --report GROUP [--survivors]
                                           kill rate per file; with --survivors the diff and
                                           file:line of every surviving mutant

The kill rate is killed / checked per file: *killed* counts a failing test, a timeout and a
crash; *checked* is every mutant given a verdict (a mutant no selected test reaches counts
as surviving). docs/RELIABILITY.md "Mutation testing" holds the measured rates and explains
the surviving mutants that are equivalent.
"""
from __future__ import annotations

import argparse
import configparser
import fnmatch
import json
import os
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
RUNS = REPO_ROOT / "mutants"
#: Default address-space limit of a run [GiB] (--memory-limit-gb).
MEMORY_LIMIT_GB = 4.0
#: Linked into a run directory (mutmut copies what it mutates and the tests) ...
RUN_LINKS = ("nip_twin", "tests")
#: ... and into its mutants/ copy: data the tests read beside the package.
DATA_LINKS = ("config", "bags", "docs", "resource", "package.xml", "setup.py")

KILLED = {"killed", "timeout", "segfault", "caught by type check"}
# mutmut's exit codes per verdict (mutmut/stats.py status_by_exit_code)
STATUS = {1: "killed", 3: "killed", 0: "survived", 5: "no tests", 33: "no tests", 34: "skipped",
          2: "interrupted", 36: "timeout", 37: "caught by type check", -24: "timeout", 24: "timeout",
          152: "timeout", 255: "timeout", -11: "segfault", -9: "segfault", None: "not checked"}


def read_groups() -> tuple[dict, dict]:
    """(shared [mutmut] options, {group: {"mutate": [globs], "tests": [args]}}) from setup.cfg."""
    cp = configparser.ConfigParser()
    cp.read(REPO_ROOT / "setup.cfg", encoding="utf-8")
    shared = dict(cp["mutmut"]) if cp.has_section("mutmut") else {}
    groups = {}
    for sec in cp.sections():
        if sec.startswith("mutate:"):
            groups[sec.split(":", 1)[1]] = {k: shlex.split(cp[sec][k]) for k in ("mutate", "tests")}
    return shared, groups


def prepare(group: str, spec: dict, shared: dict, fresh: bool) -> Path:
    """The group's run directory with its setup.cfg and links (module docstring)."""
    run = RUNS / group
    if fresh and run.exists():
        shutil.rmtree(run)
    run.mkdir(parents=True, exist_ok=True)
    for name in RUN_LINKS:
        link = run / name
        if not link.exists():
            link.symlink_to(REPO_ROOT / name)
    cfg = configparser.ConfigParser()
    cfg["mutmut"] = dict(shared)
    cfg["mutmut"]["source_paths"] = "\nnip_twin"
    cfg["mutmut"]["only_mutate"] = "\n" + "\n".join(spec["mutate"])
    # one argument a line (mutmut's setup.cfg lists); "-m", "not slow" stay two arguments
    cfg["mutmut"]["pytest_add_cli_args_test_selection"] = "\n" + "\n".join(spec["tests"])
    with open(run / "setup.cfg", "w", encoding="utf-8") as f:
        f.write(f"# written by tests/mutate.py from {REPO_ROOT / 'setup.cfg'} [mutate:{group}]\n")
        cfg.write(f)
    (run / "mutants").mkdir(exist_ok=True)
    for name in DATA_LINKS:
        link = run / "mutants" / name
        if (REPO_ROOT / name).exists() and not os.path.lexists(link):
            link.symlink_to(REPO_ROOT / name)
    return run


def results(run: Path, spec: dict) -> dict:
    """{source file: {mutant name: status}} from mutmut's .meta files of the run."""
    out = {}
    root = run / "mutants"
    for meta in sorted(root.glob("nip_twin/**/*.py.meta")):
        src = str(meta.relative_to(root))[: -len(".meta")]
        if not any(fnmatch.fnmatch(src, g) for g in spec["mutate"]):
            continue
        with open(meta, encoding="utf-8") as f:
            codes = json.load(f).get("exit_code_by_key", {})
        out[src] = {k: STATUS.get(v, "suspicious") for k, v in codes.items()}
    return out


def tally(statuses: dict) -> tuple[int, int, int]:
    """(killed, checked, not checked) of one file's mutants."""
    vals = list(statuses.values())
    unchecked = sum(v in ("not checked", "skipped", "interrupted") for v in vals)
    killed = sum(v in KILLED for v in vals)
    return killed, len(vals) - unchecked, unchecked


def report(group: str, run: Path, spec: dict, survivors: bool) -> None:
    res = results(run, spec)
    print(f"\nmutation testing, group {group!r} (mutmut {mutmut_version()}; tests: {' '.join(spec['tests'])})")
    print(f"{'file':44s} {'killed':>7s} {'checked':>8s} {'rate':>7s} {'unchecked':>10s}")
    tk = tc = tu = 0
    for src, st in res.items():
        k, c, u = tally(st)
        tk, tc, tu = tk + k, tc + c, tu + u
        rate = f"{100.0 * k / c:6.1f}%" if c else "    n/a"
        print(f"{src:44s} {k:7d} {c:8d} {rate:>7s} {u:10d}")
    if res:
        rate = f"{100.0 * tk / tc:6.1f}%" if tc else "    n/a"
        print(f"{'all':44s} {tk:7d} {tc:8d} {rate:>7s} {tu:10d}")
    else:
        print("(no results yet: run the group first)")
    if survivors:
        for src, st in res.items():
            for name, v in sorted(st.items(), key=lambda kv: _mutant_order(kv[0])):
                if v in ("survived", "no tests", "suspicious"):
                    print(f"\n--- {v}: {name} ({src}:{_line_of(run, name)})")
                    print(_diff(run, name))


def _mutant_order(name: str):
    base, _, n = name.rpartition("__mutmut_")
    return base, int(n) if n.isdigit() else 0


def _diff(run: Path, name: str) -> str:
    """The mutant's changed lines (mutmut's own diff, as ``mutmut show`` prints it)."""
    from mutmut.mutation.diff_apply import get_diff_for_mutant

    here = os.getcwd()
    os.chdir(run)           # mutmut reads its setup.cfg and mutants/ from the cwd
    try:
        text = get_diff_for_mutant(name)
    except (OSError, ValueError) as exc:      # e.g. a .meta file being written by a run
        return f"(no diff: {exc})"
    finally:
        os.chdir(here)
    return "\n".join(ln for ln in text.splitlines() if ln.startswith(("-", "+")) and not ln.startswith(("---", "+++")))


def _line_of(run: Path, name: str) -> str:
    """The line of the original file a mutant changes (its diff's first removed line)."""
    removed = [ln[1:].strip() for ln in _diff(run, name).splitlines() if ln.startswith("-")]
    module = name.partition("__mutmut_")[0].rsplit(".", 1)[0]
    path = REPO_ROOT / (module.replace(".", "/") + ".py")
    if not removed or not path.exists():
        return "?"
    func = name.partition("__mutmut_")[0].rsplit(".", 1)[1]
    func = func[2:] if func.startswith("x_") else func.rsplit("ǁ", 1)[-1]
    lines = path.read_text(encoding="utf-8").splitlines()
    start = next((i for i, ln in enumerate(lines) if f"def {func}(" in ln), 0)
    for i in range(start, len(lines)):
        if lines[i].strip() == removed[0]:
            return str(i + 1)
    return "?"


def _limit_memory(gb: float):
    """A preexec_fn setting RLIMIT_AS to ``gb`` GiB (inherited by mutmut's forked mutants), or
    None for no limit. Some mutants allocate without bound: ``svd(full_matrices=True)`` of a
    long record's Jacobian (crb.py) asked for > 10 GB on the shared machine."""
    if not gb:
        return None
    import resource

    def apply():
        lim = int(gb * 2**30)
        resource.setrlimit(resource.RLIMIT_AS, (lim, lim))
    return apply


def mutmut_version() -> str:
    try:
        from importlib.metadata import version
        return version("mutmut")
    except Exception:       # not installed: ./dev mutate installs it
        return "not installed"


def main(argv=None) -> int:
    shared, groups = read_groups()
    ap = argparse.ArgumentParser(prog="./dev mutate", description=__doc__.split("\n\n")[0])
    ap.add_argument("group", nargs="?", help=f"one of: {', '.join(groups)}")
    ap.add_argument("mutants", nargs="*", help="only the mutants matching these globs (mutmut names)")
    ap.add_argument("--list", action="store_true", help="list the groups and stop")
    ap.add_argument("--report", action="store_true", help="report the group's results without running")
    ap.add_argument("--survivors", action="store_true", help="with the report, every survivor's diff")
    ap.add_argument("--fresh", action="store_true", help="forget the group's earlier results")
    ap.add_argument("--max-children", type=int, default=1,
                    help="mutants run in parallel (default 1: the machine is shared)")
    ap.add_argument("--memory-limit-gb", type=float, default=MEMORY_LIMIT_GB,
                    help=f"address-space limit of mutmut and every mutant it runs (default {MEMORY_LIMIT_GB:g}; "
                         "0: none): a mutant that allocates more fails with MemoryError, a kill")
    a = ap.parse_args(argv)
    if a.list:
        for g, spec in groups.items():
            print(f"{g}: mutate {' '.join(spec['mutate'])}\n    tests {' '.join(spec['tests'])}")
        return 0
    if a.group not in groups:
        ap.error(f"group {a.group!r} is not one of: {', '.join(groups)} (setup.cfg [mutate:GROUP])")
    if a.max_children < 1:
        ap.error(f"--max-children {a.max_children}: must be >= 1")
    if not a.memory_limit_gb >= 0:
        ap.error(f"--memory-limit-gb {a.memory_limit_gb}: must be >= 0 (0: no limit)")
    spec = groups[a.group]
    run = prepare(a.group, spec, shared, a.fresh)
    rc = 0
    if not a.report:
        cmd = [sys.executable, "-m", "mutmut", "run", "--max-children", str(a.max_children), *a.mutants]
        rc = subprocess.run(cmd, cwd=run, preexec_fn=_limit_memory(a.memory_limit_gb)).returncode
    report(a.group, run, spec, a.survivors)
    return rc


if __name__ == "__main__":
    sys.exit(main())
