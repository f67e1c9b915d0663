"""Write tests/heavy.txt (the tests the quick tier leaves out) from a run's durations.

    ./dev test --durations=0 > run.log 2>&1
    .venv/bin/python tests/list_heavy.py run.log > tests/heavy.txt

A test is heavy when its setup + call + teardown took more than THRESHOLD_S in that run;
for a parametrized test, one heavy case makes all its cases heavy (the list names the test
without its parameters: they share fixtures, whose set-up is charged to the first case).
Tests added since are in the quick tier until the list is made again.
"""
import collections
import re
import sys

THRESHOLD_S = 5.0


def heavy(log_lines, threshold_s: float = THRESHOLD_S) -> list[str]:
    total = collections.Counter()
    for line in log_lines:
        m = re.match(r"([\d.]+)s (?:call|setup|teardown)\s+(\S+)", line)
        if m:
            total[m.group(2)] += float(m.group(1))
    return sorted({t.split("[")[0] for t, s in total.items() if s > threshold_s})


if __name__ == "__main__":
    with open(sys.argv[1]) as f:
        ids = heavy(f)
    print(f"# tests over {THRESHOLD_S:g} s in a default-tier run (made by tests/list_heavy.py): "
          "not in the quick tier")
    print("\n".join(ids))
