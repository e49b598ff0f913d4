"""The notebook templates: each plots deterministically (two runs give the same SVG bytes but the date)."""

from __future__ import annotations

import json

import pytest

from .conftest import ROOT

TEMPLATES = sorted((ROOT / "notebooks").glob("*.ipynb"))


@pytest.mark.parametrize("path", TEMPLATES, ids=lambda p: p.name)
def test_template_fixes_the_svg_ids(path):
    """matplotlib draws random SVG ids unless ``svg.hashsalt`` is set: the run comparison would see two correct
    runs differ (a quick run once failed test_reliability on exactly that)."""
    source = "".join("".join(c["source"]) for c in json.loads(path.read_text(encoding="utf-8"))["cells"])
    assert "savefig" in source, f"{path.name} saves no figure (every template draws one)"
    assert 'rcParams["svg.hashsalt"]' in source, f"{path.name} does not set svg.hashsalt"
