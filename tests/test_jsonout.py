"""Strict JSON everywhere (nip_twin/jsonout.py): non-finite numbers become null, and every
JSON file the repository ships (figure data, Foxglove layouts) parses with a reader that
refuses NaN and Infinity, as JavaScript's JSON.parse and most non-Python readers do."""

import json
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

from nip_twin.jsonout import dumps, finite

ROOT = Path(__file__).resolve().parents[1]


def _strict(text: str):
    def refuse(name):
        raise ValueError(f"{name} is not JSON")
    return json.loads(text, parse_constant=refuse)


def test_non_finite_numbers_become_null_through_containers_and_numpy():
    obj = {"a": math.nan, "b": (1.0, -math.inf), "c": np.float64("nan"), "d": np.array([0.5, np.inf]),
           "e": np.int64(3), "f": "NaN", "g": True, "h": None}
    assert finite(obj) == {"a": None, "b": [1.0, None], "c": None, "d": [0.5, None], "e": 3, "f": "NaN",
                           "g": True, "h": None}
    assert _strict(dumps(obj)) == finite(obj)
    with pytest.raises(TypeError):
        dumps({"x": object()})


def test_every_shipped_json_file_is_strict_json():
    files = subprocess.run(["git", "ls-files", "*.json"], cwd=ROOT, capture_output=True, text=True,
                           check=True).stdout.split()
    assert files, "no tracked JSON file found"
    for name in files:
        try:
            _strict((ROOT / name).read_text())
        except ValueError as exc:
            pytest.fail(f"{name}: {exc}")
