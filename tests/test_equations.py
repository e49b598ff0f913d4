"""docs/equations.md: every entry resolves to a function whose docstring cites that equation."""

from __future__ import annotations

import importlib
import inspect
import re

import pytest

from .conftest import ROOT

DOC = ROOT / "docs" / "equations.md"
#: a table row of the index: | Eq. N | what | `isolator.module:function`, ... |
ROW = re.compile(r"^\|\s*(?P<eq>\d+)\s*\|(?P<what>[^|]*)\|(?P<refs>[^|]*)\|\s*$")
REF = re.compile(r"`(?P<module>isolator(?:\.\w+)*):(?P<name>\w+(?:\.\w+)?)`")
CITE = re.compile(r"Eqs?\.\s*(?P<list>\d+[a-z]?(?:\s*(?:,|-|–|and)\s*\d+[a-z]?)*)")


def cited_equations(doc: str) -> set[int]:
    """Equation numbers a docstring cites: ``Eq. 32``, ``Eqs. 27-35``, ``Eqs. 41, 42 and 45``."""
    out: set[int] = set()
    for m in CITE.finditer(doc):
        for part in re.split(r",|and", m["list"]):
            ends = [int(re.sub(r"[a-z]", "", p)) for p in re.split(r"-|–", part.strip()) if p.strip()]
            out.update(range(ends[0], ends[-1] + 1))
    return out


def index_entries() -> list[tuple[int, str, str]]:
    rows = []
    for line in DOC.read_text(encoding="utf-8").splitlines():
        m = ROW.match(line)
        if m:
            refs = REF.findall(m["refs"])
            assert refs, f"docs/equations.md: Eq. {m['eq']} names no function (`isolator.module:function`)"
            rows.extend((int(m["eq"]), mod, name) for mod, name in refs)
    return rows


def test_citation_parser():
    assert cited_equations("Eq. 32 and Eqs. 27-29, 41 and 45") == {27, 28, 29, 32, 41, 45}
    assert cited_equations("no equation") == set()


def test_index_is_complete_enough():
    eqs = {eq for eq, _, _ in index_entries()}
    # the equations the model, solvers, stiffness and singularity stages implement
    for must in (1, 17, 20, 21, 22, 25, 27, 28, 31, 32, 33, 35, 40, 41, 42, 43, 45, 46, 47, 48, 49, 50):
        assert must in eqs, f"Eq. {must} is not in docs/equations.md"


def test_conventions_stated_once():
    text = DOC.read_text(encoding="utf-8")
    assert "## Conventions" in text
    assert "q_r1, q_r2, q_r3, q_r0, q_d1, q_d2, q_d3, q_d0" in text


@pytest.mark.parametrize("eq,module,name", index_entries(), ids=lambda v: str(v))
def test_entry_resolves_and_cites(eq, module, name):
    obj = importlib.import_module(module)
    for part in name.split("."):
        obj = getattr(obj, part)
    doc = inspect.getdoc(obj) or ""
    assert eq in cited_equations(doc), f"{module}:{name} does not cite Eq. {eq} in its docstring"
