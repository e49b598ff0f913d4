"""Configuration loading and validation against the package's JSON Schema, ``isolator/schemas/config.schema.yaml``
(package data: a built wheel validates a config outside the checkout; the workflow links to the same file).

Errors are :class:`ConfigError` with a one-line message that names the offending key
(dotted path) and what was expected. Defaults of the schema are filled in place.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping, MutableMapping
from pathlib import Path
from typing import Any

import yaml
from jsonschema import Draft202012Validator, validators
from jsonschema.exceptions import ValidationError

__all__ = ["ConfigError", "SCHEMA_PATH", "load_schema", "validate_config", "read_yaml", "load_config", "main"]

#: The schema, shipped as package data (so a built wheel validates a config outside the checkout).
SCHEMA_PATH = Path(__file__).resolve().parent / "schemas" / "config.schema.yaml"


class ConfigError(ValueError):
    """A configuration that does not match the schema or the model's constraints."""


def _extend_with_default(validator_class: type) -> type:
    validate_properties = validator_class.VALIDATORS["properties"]

    def set_defaults(validator, properties, instance, schema):  # type: ignore[no-untyped-def]
        if isinstance(instance, MutableMapping):
            for prop, sub in properties.items():
                if "default" in sub and prop not in instance:
                    instance[prop] = _copy(sub["default"])
        yield from validate_properties(validator, properties, instance, schema)

    return validators.extend(validator_class, {"properties": set_defaults})


def _copy(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {k: _copy(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_copy(v) for v in value]
    return value


_DefaultingValidator = _extend_with_default(Draft202012Validator)


def load_schema(path: str | Path = SCHEMA_PATH) -> dict[str, Any]:
    """Read the JSON Schema (YAML) of the configuration."""
    with open(path, encoding="utf-8") as fh:
        return yaml.safe_load(fh)


def _path(parts: Any) -> str:
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out or "<top level>"


def _describe(err: ValidationError) -> str:
    where = _path(err.absolute_path)
    desc = err.schema.get("description") if isinstance(err.schema, Mapping) else None
    if err.validator == "additionalProperties":
        allowed = sorted(err.schema.get("properties", {}))
        extra = sorted(set(err.instance) - set(allowed)) if isinstance(err.instance, Mapping) else []
        return f"{where}: unknown key(s) {', '.join(map(repr, extra))}; allowed: {', '.join(allowed)}"
    if err.validator == "required":
        return f"{where}: {err.message}"
    msg = f"{where}: {err.message}"
    if desc:
        msg += f" (expected {desc})"
    return msg


def _non_finite(obj: Any, parts: tuple = ()) -> str | None:
    if isinstance(obj, Mapping):
        for k, v in obj.items():
            hit = _non_finite(v, parts + (k,))
            if hit:
                return hit
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            hit = _non_finite(v, parts + (i,))
            if hit:
                return hit
    elif isinstance(obj, float) and not math.isfinite(obj):
        return _path(parts)
    return None


def _semantic_checks(cfg: Mapping[str, Any]) -> None:
    g = cfg["geometry"]
    if g["u"] >= g["d"]:
        raise ConfigError(f"geometry.u: {g['u']} must be smaller than geometry.d ({g['d']}), mm")
    if g["variant"] == "custom" and "joints" not in g:
        raise ConfigError("geometry.joints: variant 'custom' needs joints {a: 6x3, b: 6x3} in mm")
    if g["variant"] != "custom" and "joints" in g:
        raise ConfigError(f"geometry.joints: only used with variant 'custom' (variant is {g['variant']!r})")
    if g["variant"] == "custom":
        from .geometry import check_joint_layout  # numpy only; the schema has checked the 6 x 3 shape

        try:
            check_joint_layout(g["joints"]["a"], g["joints"]["b"])
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
    known = {"paper_table", "paper_formula", "control"}
    if g["variant"] == "custom":
        known.add(g.get("name", "custom"))
    for key in ("geometries", "surface_geometries"):
        for name in cfg["singularity"][key]:
            if name not in known:
                raise ConfigError(
                    f"singularity.{key}: {name!r} is not paper_table, paper_formula, control or the name of the "
                    "configured custom geometry (geometry.name)"
                )
    for key in ("alpha_deg", "beta_deg"):
        rng = cfg["design"][key]
        if rng["start"] > rng["stop"] or (rng["num"] > 1 and rng["start"] == rng["stop"]):
            raise ConfigError(
                f"design.{key}: start ({rng['start']}) must be smaller than stop ({rng['stop']}) when num > 1"
            )
    sw = cfg["stiffness"]["theta_sweep_deg"]
    if sw["start"] >= sw["stop"]:
        raise ConfigError(f"stiffness.theta_sweep_deg: start ({sw['start']}) must be smaller than stop ({sw['stop']})")


def validate_config(cfg: MutableMapping[str, Any], schema: Mapping[str, Any] | None = None) -> None:
    """Validate ``cfg`` in place (filling defaults); raise :class:`ConfigError` on the first problem.

    Parameters
    ----------
    cfg : mutable mapping
        The configuration as loaded from YAML (Snakemake's ``config``).
    schema : mapping, optional
        The JSON Schema; default :data:`SCHEMA_PATH`.

    Raises
    ------
    ConfigError
        One line: dotted key path, what is wrong, what was expected.
    """
    if not isinstance(cfg, MutableMapping):
        raise ConfigError(f"<top level>: the configuration must be a mapping; got {type(cfg).__name__}")
    bad = _non_finite(cfg)
    if bad:
        raise ConfigError(f"{bad}: NaN or infinity is not allowed (expected a finite number)")
    schema = load_schema() if schema is None else schema
    validator = _DefaultingValidator(schema)
    errors = sorted(validator.iter_errors(cfg), key=lambda e: (len(list(e.absolute_path)), str(e.path)))
    if errors:
        # the most specific error of the first offending key
        err = errors[0]
        best = max(
            (e for e in errors if list(e.absolute_path)[:1] == list(err.absolute_path)[:1]),
            key=lambda e: len(list(e.absolute_path)),
        )
        raise ConfigError(_describe(best))
    _semantic_checks(cfg)


def read_yaml(path: str | Path) -> Any:
    """Read a YAML file (empty file -> ``{}``).

    Raises
    ------
    ConfigError
        The file cannot be read or is not valid YAML; one line naming the file.
    """
    try:
        with open(path, encoding="utf-8") as fh:
            data = yaml.safe_load(fh)
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read the configuration ({exc.strerror})") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from None
    return {} if data is None else data


def load_config(path: str | Path) -> dict[str, Any]:
    """Load a YAML configuration file and validate it (defaults filled).

    Raises
    ------
    ConfigError
        The file cannot be read or parsed, or does not validate.
    """
    cfg = read_yaml(path)
    validate_config(cfg)
    return cfg


def main(argv: list[str] | None = None) -> int:
    """``python -m isolator.config FILE``: validate a configuration file, print one line."""
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python -m isolator.config CONFIG.yaml", file=sys.stderr)
        return 2
    try:
        load_config(args[0])
    except ConfigError as exc:
        print(f"config error: {exc}", file=sys.stderr)
        return 1
    print(f"{args[0]}: valid")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
