"""Security basics (issue 8, case 7): configurations and bags are parsed as data only, and
sizes read from a file are bounded before anything is allocated.

* the package's own source has no code-execution or unsafe-deserialisation primitives
  (checked on its syntax tree, so a comment or a docstring cannot hide or fake one);
* YAML tags that would construct Python objects are refused in parameter files (the
  command is not run) and in a bag's metadata.yaml;
* a parameter file and a bag's metadata.yaml larger than their limits are refused from
  their size alone; an MCAP chunk declaring a huge uncompressed size is refused before
  decompression (the record-length case is ``tests/bags/test_reader.py::test_huge_length_field...``).
"""
from __future__ import annotations

import ast
import struct
from pathlib import Path

import pytest

from nip_twin import bags
from nip_twin.params import MAX_PARAMETER_FILE_BYTES, NipParameters, ParameterError

from tests.bags.bag_helpers import QOS, find_msg, state_bytes, typestore

PACKAGE = Path(__file__).resolve().parents[1] / "nip_twin"

#: module imports that deserialize code or objects
FORBIDDEN_MODULES = {"pickle", "cPickle", "dill", "marshal", "shelve", "cloudpickle", "jsonpickle"}
#: builtins that run text as code
FORBIDDEN_CALLS = {"eval", "exec", "compile", "__import__"}
#: attribute calls: (object name, attribute) -> why
FORBIDDEN_ATTRS = {("yaml", "load"): "yaml.load", ("yaml", "unsafe_load"): "yaml.unsafe_load",
                   ("yaml", "full_load"): "yaml.full_load", ("os", "system"): "os.system",
                   ("os", "popen"): "os.popen"}


def _violations(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(), str(path))
    out = []
    for node in ast.walk(tree):
        where = f"{path.name}:{getattr(node, 'lineno', '?')}"
        if isinstance(node, ast.Import):
            out += [f"{where}: import {a.name}" for a in node.names if a.name.split(".")[0] in FORBIDDEN_MODULES]
        elif isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] in FORBIDDEN_MODULES:
            out.append(f"{where}: from {node.module} import ...")
        elif isinstance(node, ast.Call):
            f = node.func
            if isinstance(f, ast.Name) and f.id in FORBIDDEN_CALLS:
                out.append(f"{where}: {f.id}()")
            if isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name) and (f.value.id, f.attr) in FORBIDDEN_ATTRS:
                out.append(f"{where}: {FORBIDDEN_ATTRS[(f.value.id, f.attr)]}()")
            for kw in node.keywords:   # shell=True, allow_pickle=True
                if kw.arg in ("shell", "allow_pickle") and isinstance(kw.value, ast.Constant) and kw.value.value:
                    out.append(f"{where}: {kw.arg}=True")
    return out


def test_the_package_has_no_code_execution_primitives():
    files = sorted(PACKAGE.rglob("*.py"))
    assert len(files) > 15
    found = [v for f in files for v in _violations(f)]
    assert not found, "\n".join(found)


def test_the_scan_finds_what_it_looks_for(tmp_path):
    """The scanner itself: each forbidden form in a sample file is reported."""
    sample = tmp_path / "sample.py"
    sample.write_text("import pickle\nfrom marshal import loads\nimport yaml, os, numpy as np, subprocess\n"
                      "eval('1')\nyaml.load('a')\nos.system('true')\nnp.load('f', allow_pickle=True)\n"
                      "subprocess.run('true', shell=True)\nyaml.safe_load('a')  # fine\n")
    found = _violations(sample)
    assert len(found) == 7, found


def test_a_parameter_file_with_a_python_tag_is_refused_and_not_run(tmp_path):
    marker = tmp_path / "pwned"
    f = tmp_path / "evil.yaml"
    f.write_text(f"/**:\n  ros__parameters:\n    speed_mpm: !!python/object/apply:os.system ['touch {marker}']\n")
    with pytest.raises(ParameterError, match="evil.yaml"):
        NipParameters.from_yaml(f)
    assert not marker.exists()


def test_a_parameter_file_is_bounded_before_reading(tmp_path):
    f = tmp_path / "huge.yaml"
    with open(f, "wb") as fh:
        fh.truncate(MAX_PARAMETER_FILE_BYTES + 1)     # sparse: nothing is written or read
    with pytest.raises(ParameterError, match=f"huge.yaml is {MAX_PARAMETER_FILE_BYTES + 1} bytes, more than"):
        NipParameters.from_yaml(f)


def _compressed_bag(path: Path) -> Path:
    ts = typestore()
    w = bags.BagWriter(path, fsync=False, compress=True)
    d, h = bags.msgdef_for("nip_twin_msgs/msg/NipState", find_msg)
    w.add_topic("/nip/state", "nip_twin_msgs/msg/NipState", d, h, QOS)
    for k in range(200):
        w.write("/nip/state", 100_000_000_000 + k * 1_000_000, state_bytes(ts, k))
    w.close()
    (mcap,) = path.glob("*.mcap")
    return mcap


def test_a_chunk_declaring_a_huge_size_is_refused_before_decompressing(tmp_path):
    mcap = _compressed_bag(tmp_path / "b")
    assert len(list(bags.BagReader(mcap).iter_messages())) == 200
    data = bytearray(mcap.read_bytes())
    pos, patched = len(bags.MCAP_MAGIC), 0
    while pos + 9 <= len(data):
        opcode, length = struct.unpack_from("<BQ", data, pos)
        if opcode == 0x06:                     # Chunk: start, end (u64), uncompressed_size (u64), ...
            struct.pack_into("<Q", data, pos + 9 + 16, 1 << 62)
            patched += 1
        pos += 9 + length
    assert patched >= 1
    bad = tmp_path / "bomb.mcap"
    bad.write_bytes(bytes(data))
    r = bags.BagReader(bad)
    assert list(r.iter_messages()) == []
    assert r.problems and any("more than the" in p and "bomb.mcap" in p for p in r.problems), r.problems
