"""The documents point at things that exist.

- Every relative link (and its #anchor) in README.md and docs/*.md resolves to a tracked file.
- Every repository path they cite (``nip_twin/model.py``, ``tests/test_x.py::test_y``,
  ``config/*.yaml``, an interface ``nip_twin_msgs/msg/NipState``) is tracked by git.
  What a path may start with and what exists both come from ``git ls-files``, never from
  the disk: ``runs/`` made by ``./dev demo``, build outputs and other leftovers neither
  make a cited path citable nor make one exist.
- No tracked file cites the derivation notes a clone does not have (the model is
  docs/model.md) or a directory outside the repository.
- docs/model.md numbers its equations (1)..(N) once each, and every "docs/model.md eq. (k)"
  or "section k" citation in a tracked text file names one that exists; it names every
  parameter of ``nip_twin.params.SPECS``.
"""

import fnmatch
import functools
import re
import subprocess
from pathlib import Path, PurePosixPath

import pytest

REPO = Path(__file__).resolve().parents[1]
DOCS = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
MODEL_DOC = REPO / "docs" / "model.md"

# The strings are split so that this file does not cite them itself.
FORBIDDEN = ("MODEL" + ".md", ".." + "/shared")

LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
_SEP = r"\s*(?:,|-|–|and)\s*"
MODEL_CITE = re.compile(r"model\.md(?:\]\([^)]*\))?\s+(?:(eqs?\.)\s+(\(\d+\)(?:%s\(\d+\))*)|(sections?)\s+(\d+(?:%s\d+)*))"
                        % (_SEP, _SEP))


@functools.cache
def _tracked_names() -> tuple[str, ...]:
    """The repository's files as git tracks them (paths relative to REPO, '/'-separated)."""
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=REPO, capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return ()
    return tuple(name for name in out.decode().split("\0") if name)


def _tracked_files() -> list[Path]:
    names = _tracked_names()
    if not names:
        pytest.skip("not a git checkout")
    return [REPO / name for name in names]


@functools.cache
def _tracked_dirs() -> frozenset[str]:
    return frozenset(str(d) for n in _tracked_names() for d in PurePosixPath(n).parents if str(d) != ".")


def _is_tracked(rel: str) -> bool:
    """A tracked file or a directory holding one (rel: relative to REPO, no '..' left)."""
    rel = rel.rstrip("/")
    return rel in _tracked_names() or rel in _tracked_dirs()


def _cited_path_pattern(top_dirs) -> re.Pattern:
    return re.compile(r"(?<![\w./-])((?:%s)/[\w./*-]*[\w*])" % "|".join(map(re.escape, sorted(top_dirs))))


@functools.cache
def _cited_path() -> re.Pattern:
    """A path in prose that starts with a tracked top-level directory (not a dot one)."""
    _tracked_files()   # skips outside a git checkout
    tops = {n.split("/", 1)[0] for n in _tracked_dirs() if "/" not in n and not n.startswith(".")}
    return _cited_path_pattern(tops)


def _slug(heading: str) -> str:
    """GitHub's anchor for a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


def _anchors(md: Path) -> set[str]:
    out: set[str] = set()
    seen: dict[str, int] = {}
    fenced = False
    for line in md.read_text().splitlines():
        if line.startswith("```"):
            fenced = not fenced
        m = None if fenced else re.match(r"#{1,6}\s+(.*?)\s*#*\s*$", line)
        if m:
            slug = _slug(m.group(1))
            n = seen.get(slug, 0)
            seen[slug] = n + 1
            out.add(slug if n == 0 else f"{slug}-{n}")
    return out


def _exists(cited: str) -> bool:
    """Whether git tracks the cited path (a file, a directory, a glob, or a ROS interface)."""
    if "*" in cited:
        return any(fnmatch.fnmatchcase(n, cited) for n in _tracked_names())
    if _is_tracked(cited):
        return True
    # A ROS interface name: nip_twin_msgs/msg/NipState or nip_twin_msgs/NipState.
    parts = cited.split("/")
    if parts[0] == "nip_twin_msgs":
        if len(parts) == 3:
            return _is_tracked(f"{cited}.{parts[1]}")
        if len(parts) == 2:
            return any(_is_tracked(f"nip_twin_msgs/{kind}/{parts[1]}.{kind}") for kind in ("msg", "srv"))
    return False


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: str(p.relative_to(REPO)))
def test_relative_links_resolve(doc):
    bad = []
    for target in LINK.findall(doc.read_text()):
        if re.match(r"[a-z][a-z0-9+.-]*:", target):       # http:, https:, mailto:
            continue
        path, _, anchor = target.partition("#")
        dest = (doc.parent / path).resolve() if path else doc
        if not dest.is_relative_to(REPO) or not (dest == REPO or _is_tracked(dest.relative_to(REPO).as_posix())):
            bad.append(f"{target}: no such tracked file")
        elif anchor and dest.suffix == ".md" and anchor not in _anchors(dest):
            bad.append(f"{target}: no heading #{anchor} in {dest.relative_to(REPO)}")
    assert not bad, f"{doc.relative_to(REPO)}: " + "; ".join(bad)


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: str(p.relative_to(REPO)))
def test_cited_repository_paths_exist(doc):
    missing = sorted({c for c in _cited_path().findall(doc.read_text()) if not _exists(c)})
    assert not missing, f"{doc.relative_to(REPO)} cites paths that do not exist: {missing}"


def test_the_path_checks_can_fail(tmp_path):
    assert _exists("nip_twin/model.py") and _exists("config/*.yaml") and _exists("nip_twin_msgs/msg/NipState")
    assert _exists("nip_twin_msgs/Kick")
    assert not _exists("nip_twin/no_such_module.py") and not _exists("nip_twin_msgs/msg/NoSuch")
    # Untracked things on disk are not the repository: the venv `./dev` made, `runs/` of the demo.
    assert (REPO / "dev").is_file() and _exists("dev") and not _exists(".venv/bin/python")
    assert _cited_path().findall("runs/demo_1/monitor.mcap and build/nip_twin") == []
    assert _cited_path().findall("see `tests/test_params.py::test_paper_delays` and docs/model.md.") == [
        "tests/test_params.py", "docs/model.md"]
    cites = MODEL_CITE.findall("docs/model.md eq. (15), 0 < δ0; docs/model.md eqs.\n    (11)-(12); "
                               "[docs/model.md](model.md#x) section 9; docs/model.md sections 2-5")
    assert cites == [("eq.", "(15)", "", ""), ("eqs.", "(11)-(12)", "", ""), ("", "", "section", "9"),
                     ("", "", "sections", "2-5")]
    md = tmp_path / "x.md"
    md.write_text("# Top\n## 2. The hold: what `δ0` is\n```\n# not a heading\n```\n## Top\n")
    assert _anchors(md) == {"top", "2-the-hold-what-δ0-is", "top-1"}


def test_no_tracked_file_cites_files_outside_the_repository():
    hits = []
    for f in _tracked_files():
        if not f.is_file():
            continue
        data = f.read_bytes()
        hits += [f"{f.relative_to(REPO)}: {s}" for s in FORBIDDEN if s.encode() in data]
    assert not hits, "cite docs/model.md instead: " + "; ".join(hits)


def _equations() -> list[int]:
    return [int(n) for n in re.findall(r"^ {4}.*\s\((\d+)\)\s*$", MODEL_DOC.read_text(), re.M)]


def _sections() -> set[int]:
    return {int(n) for n in re.findall(r"^## (\d+)\. ", MODEL_DOC.read_text(), re.M)}


def test_model_doc_numbers_each_equation_once_in_order():
    eqs = _equations()
    assert eqs == list(range(1, len(eqs) + 1)) and len(eqs) >= 30, eqs


def test_citations_of_model_doc_name_existing_equations_and_sections():
    eqs, sections = set(_equations()), _sections()
    bad, count = [], 0
    for f in _tracked_files():
        if f.suffix not in (".py", ".md", ".yaml", ".msg", ".srv", ".txt") or not f.is_file():
            continue
        for eq_kind, eq_nums, sec_kind, sec_nums in MODEL_CITE.findall(f.read_text(errors="replace")):
            known = eqs if eq_kind else sections
            count += 1
            bad += [f"{f.relative_to(REPO)}: {eq_kind or sec_kind} {n}"
                    for n in map(int, re.findall(r"\d+", eq_nums or sec_nums)) if n not in known]
    assert count >= 10   # the citations are found at all
    assert not bad, bad


def test_model_doc_names_every_parameter():
    from nip_twin.params import SPECS

    text = MODEL_DOC.read_text()
    missing = [s.name for s in SPECS if f"`{s.name}`" not in text]
    assert not missing, missing
