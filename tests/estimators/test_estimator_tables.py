"""docs/scripts/estimator_tables.py, the generator of the estimators' tables in docs/monitor.md:
the documented rows are what it produces now, and its options are the documented ones."""

import importlib.util
import os

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


@pytest.fixture(scope="module")
def tables():
    path = os.path.join(REPO, "docs", "scripts", "estimator_tables.py")
    spec = importlib.util.spec_from_file_location("estimator_tables", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_docs_accuracy_table_is_measured(tables):
    """Rows of the accuracy table in docs/monitor.md are what
    `python docs/scripts/estimator_tables.py --accuracy-table` produces now (not typed by
    hand)."""
    with open(os.path.join(REPO, "docs", "monitor.md"), encoding="utf-8") as fh:
        doc = fh.read()
    for case in ((1000.0, 80.0, 1.0, None), (10000.0, 200.0, -1.0, None),
                 (1000.0, 80.0, 0.0, 20.0)):
        row = tables.accuracy_row(*case)
        assert row in doc, row
    assert tables.ACCURACY_HEADER in doc


def test_options(tables, capsys):
    """No option: the help, naming the three documented options; exit status 0."""
    assert tables.main([]) == 0
    out = capsys.readouterr().out
    for opt in ("--accuracy-table", "--simulator-table", "--plot"):
        assert opt in out
    with pytest.raises(SystemExit):
        tables.main(["--no-such-option"])
