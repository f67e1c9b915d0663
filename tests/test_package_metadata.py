"""The package's metadata is real: package.xml and setup.py name the same maintainer (a
reachable address, not a placeholder) and the same licence, and LICENSE holds that licence."""

import ast
import xml.etree.ElementTree as ET
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
#: SPDX identifier -> a line only that licence's standard text has.
LICENSE_TEXTS = {"Apache-2.0": "Apache License\n                           Version 2.0, January 2004"}


def _setup_keywords() -> dict:
    tree = ast.parse((REPO / "setup.py").read_text())
    call = next(n for n in ast.walk(tree) if isinstance(n, ast.Call) and getattr(n.func, "id", "") == "setup")
    return {k.arg: k.value.value for k in call.keywords if isinstance(k.value, ast.Constant)}


def test_maintainer_and_license_agree_and_are_not_placeholders():
    root = ET.parse(REPO / "package.xml").getroot()
    maintainer, license_ = root.find("maintainer"), root.find("license").text.strip()
    email = maintainer.get("email")
    assert "@" in email and not email.endswith((".invalid", ".example", ".test")), email
    setup = _setup_keywords()
    assert (setup["maintainer"], setup["maintainer_email"], setup["license"]) == (
        maintainer.text.strip(), email, license_)
    assert license_ in LICENSE_TEXTS, f"no LICENSE check for {license_}"
    assert LICENSE_TEXTS[license_] in (REPO / "LICENSE").read_text()
