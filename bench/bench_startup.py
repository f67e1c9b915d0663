"""Start-up of quick `nip-twin` commands: `params`, `--help` (issue 23 item 17).

    .venv/bin/python bench/bench_startup.py [--exe PATH] [--json out.json] [--quick]

Wall time of a whole process, best of N, for:
1. baseline: `python -c pass` with the same interpreter (the floor every command pays);
2. `python -m nip_twin.cli params` and `... --help` (the package from this checkout);
3. the installed `nip-twin` script (``--exe``; default: `nip-twin` on PATH, e.g. after
   `./dev setup` / `eval "$(./dev env)"`), if there is one: it adds the script's own start.
Wall and the child's CPU time (user + sys; steadier on a loaded machine), each the best of N.
The ratio is against the baseline of the same run; the goal is <= 0.3 s absolute on the
development machine (issue 23), stated beside the ratio.
"""

from __future__ import annotations

import os
import resource
import shutil
import subprocess
import sys

from _common import ROOT, best_of, cli, finish, row

BENCH = "startup"


def _timed(cmd, repeat, checkout=True):
    """Best wall time of the process ``cmd``; ``checkout``: with this checkout's nip_twin first
    on the path (the installed script runs in the environment as it is)."""
    env = dict(os.environ)
    if checkout:
        env["PYTHONPATH"] = ROOT + os.pathsep + os.environ.get("PYTHONPATH", "")

    def run():
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True, env=env, cwd="/")
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        return (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)

    best_cpu = float("inf")
    wall = float("inf")
    for _ in range(repeat):       # the child's own CPU time: steadier than wall on a loaded machine
        t = best_of(run, 1)
        wall, best_cpu = min(wall, t.wall), min(best_cpu, t.out)
    return wall, best_cpu


def main(argv=None):
    ap = cli(__doc__.splitlines()[0], lambda a: a.add_argument("--exe", help="the installed nip-twin script"))
    args = ap.parse_args(argv)
    repeat = 3 if args.quick else 10
    py = sys.executable
    base, base_cpu = _timed([py, "-c", "pass"], repeat)
    rows = [row(BENCH, "python -c pass", base, "s", note=f"the interpreter's own start (baseline); "
                f"CPU {base_cpu:.3f} s")]
    cases = [("params", [py, "-m", "nip_twin.cli", "params"]), ("--help", [py, "-m", "nip_twin.cli", "--help"])]
    exe = args.exe or shutil.which("nip-twin")
    if exe:
        cases += [(f"installed {os.path.basename(exe)} params", [exe, "params"]),
                  (f"installed {os.path.basename(exe)} --help", [exe, "--help"])]
    for name, cmd in cases:
        t, cpu = _timed(cmd, repeat, checkout=not name.startswith("installed"))
        rows.append(row(BENCH, f"nip-twin {name}" if not name.startswith("installed") else name, t, "s",
                        baseline="python -c pass", baseline_value=base, goal="<= 0.3 s",
                        cpu_ratio=cpu / base_cpu if base_cpu > 0 else None, note=f"CPU {cpu:.3f} s"))
    finish(args, rows)


if __name__ == "__main__":
    main()
