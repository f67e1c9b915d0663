"""The documents point at things that exist.

- Every relative link (and its #anchor) in README.md and docs/*.md resolves.
- Every repository path they cite (``nip_twin/model.py``, ``tests/test_x.py::test_y``,
  ``config/*.yaml``, an interface ``nip_twin_msgs/msg/NipState``) exists.
- No tracked file cites the derivation notes a clone does not have (the model is
  docs/model.md) or a directory outside the repository.
- docs/model.md numbers its equations (1)..(N) once each, and every "docs/model.md eq. (k)"
  or "section k" citation in a tracked text file names one that exists; it names every
  parameter of ``nip_twin.params.SPECS``.
"""

import re
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DOCS = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
MODEL_DOC = REPO / "docs" / "model.md"

# The strings are split so that this file does not cite them itself.
FORBIDDEN = ("MODEL" + ".md", ".." + "/shared")

LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
TOP_DIRS = sorted(p.name for p in REPO.iterdir()
                  if p.is_dir() and not p.name.startswith(".") and p.name not in ("build", "install", "log"))
CITED_PATH = re.compile(r"(?<![\w./-])((?:%s)/[\w./*-]*[\w*])" % "|".join(map(re.escape, TOP_DIRS)))
_SEP = r"\s*(?:,|-|–|and)\s*"
MODEL_CITE = re.compile(r"model\.md(?:\]\([^)]*\))?\s+(?:(eqs?\.)\s+(\(\d+\)(?:%s\(\d+\))*)|(sections?)\s+(\d+(?:%s\d+)*))"
                        % (_SEP, _SEP))


def _tracked_files() -> list[Path]:
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=REPO, capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    return [REPO / name for name in out.decode().split("\0") if name]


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
    if "*" in cited:
        return any(REPO.glob(cited))
    if (REPO / cited).exists():
        return True
    # A ROS interface name: nip_twin_msgs/msg/NipState or nip_twin_msgs/NipState.
    parts = cited.split("/")
    if parts[0] == "nip_twin_msgs":
        if len(parts) == 3:
            return (REPO / f"{cited}.{parts[1]}").is_file()
        if len(parts) == 2:
            return any((REPO / "nip_twin_msgs" / kind / f"{parts[1]}.{kind}").is_file() for kind in ("msg", "srv"))
    return False


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: str(p.relative_to(REPO)))
def test_relative_links_resolve(doc):
    bad = []
    for target in LINK.findall(doc.read_text()):
        if re.match(r"[a-z][a-z0-9+.-]*:", target):       # http:, https:, mailto:
            continue
        path, _, anchor = target.partition("#")
        dest = (doc.parent / path).resolve() if path else doc
        if not dest.exists():
            bad.append(f"{target}: no such file")
        elif anchor and dest.suffix == ".md" and anchor not in _anchors(dest):
            bad.append(f"{target}: no heading #{anchor} in {dest.relative_to(REPO)}")
    assert not bad, f"{doc.relative_to(REPO)}: " + "; ".join(bad)


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: str(p.relative_to(REPO)))
def test_cited_repository_paths_exist(doc):
    missing = sorted({c for c in CITED_PATH.findall(doc.read_text()) if not _exists(c)})
    assert not missing, f"{doc.relative_to(REPO)} cites paths that do not exist: {missing}"


def test_the_path_checks_can_fail(tmp_path):
    assert _exists("nip_twin/model.py") and _exists("config/*.yaml") and _exists("nip_twin_msgs/msg/NipState")
    assert _exists("nip_twin_msgs/Kick")
    assert not _exists("nip_twin/no_such_module.py") and not _exists("nip_twin_msgs/msg/NoSuch")
    assert CITED_PATH.findall("see `tests/test_params.py::test_paper_delays` and docs/model.md.") == [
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
