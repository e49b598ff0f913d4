"""The registry of the FK methods (isolator.fk.methods): the one list of names, and what derives from it."""

from __future__ import annotations

import re

import pytest
import yaml

from isolator import cli
from isolator.fk import methods as M

from ..conftest import ROOT


def test_registry_is_consistent():
    assert M.ALL_METHODS == tuple(M.REGISTRY) and len(set(M.ALL_METHODS)) == len(M.ALL_METHODS)
    # the iterative methods (traces, timing); all_modes (homotopy, issue 14) is only in ALL_METHODS
    assert M.METHODS == tuple(m for m in M.REGISTRY if M.REGISTRY[m].iterative)
    assert set(M.ALL_METHODS) - set(M.METHODS) == {"all_modes"}
    assert sorted(M.METHOD_CODES.values()) == list(range(len(M.COMPILED_METHODS)))
    assert {m.name for m in M.REGISTRY.values() if m.compiled} == set(M.COMPILED_METHODS)
    assert {m: M.REGISTRY[m].claim for m in M.METHODS if M.REGISTRY[m].claim} == {
        "broyden_paper": "F1", "newton_euler": "F2", "newton_dq": "F3",
    }  # fmt: skip
    assert all(m.unknowns in ("dq", "euler") for m in M.REGISTRY.values())
    assert len(M.STATUS_NAMES) == len(M.STATUS_MESSAGES) == 5
    assert M.STATUS_NAMES[M.STATUS_CONVERGED] == "converged" and M.STATUS_NAMES[M.STATUS_SINGULAR] == "singular"


def test_update_rules_exist():
    from isolator.fk import reference

    for m in M.REGISTRY.values():
        assert callable(getattr(reference, m.update)), m


def test_config_schema_lists_the_compiled_methods():
    """The schema keeps its own enum of timing.methods (JSON Schema cannot import); it must equal the registry."""
    schema = yaml.safe_load((ROOT / "src" / "isolator" / "schemas" / "config.schema.yaml").read_text())
    methods = schema["properties"]["timing"]["properties"]["methods"]
    assert methods["items"]["enum"] == list(M.COMPILED_METHODS)
    assert methods["default"] == list(M.COMPILED_METHODS)


def test_cli_choices_are_the_registry():
    fk = next(a for a in cli.build_parser()._subparsers._group_actions[0].choices["fk"]._actions if a.dest == "method")
    assert tuple(fk.choices) == M.ALL_METHODS


def test_no_other_list_of_method_names():
    """Outside the registry, source files never list the methods (a verdict may name two or three of them)."""
    name = "[\"'](?:" + "|".join(M.METHODS) + ")[\"']"
    pattern = re.compile(rf"[\[(]\s*{name}\s*,\s*{name}\s*,\s*{name}\s*,\s*{name}")
    for path in list((ROOT / "src" / "isolator").rglob("*.py")) + list((ROOT / "workflow").rglob("*.smk")):
        if path.name == "methods.py":
            continue
        assert not pattern.search(path.read_text(encoding="utf-8")), path


def test_method_info():
    assert M.method_info("broyden").options == ("restart_after", "skip_tol")
    with pytest.raises(ValueError, match="method must be one of"):
        M.method_info("bisection")
