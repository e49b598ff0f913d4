"""Helpers of the stage boundary: a job's config sections, parsed once into typed objects."""

from __future__ import annotations

from typing import Any

__all__ = ["job_section"]


def job_section(job: Any, section: str) -> dict[str, Any]:
    """A config section of a Snakemake job, overlaid by the job's geometry file if it has one.

    Stages that run on a layout produced by another stage (the design study's
    ``results/design/recommended.yaml``) name that file as the input ``geometry``; the stage
    scripts then read ``geometry:`` (and e.g. ``workspace:``) from it instead of the run's config.
    Keys of the file's section override those of ``job.params[section]``.

    Parameters
    ----------
    job : snakemake.script.Snakemake
        The ``snakemake`` object of a script.
    section : str
        ``"geometry"`` or another top-level config key the job has as a param.

    Returns
    -------
    dict

    Raises
    ------
    isolator.config.ConfigError
        The geometry file cannot be read or does not validate (one line naming the file).
    """
    from ..config import ConfigError, read_yaml, validate_config

    base = dict(getattr(job.params, section, {}) or {})
    path = dict(job.input.items()).get("geometry")
    if path is None:
        return base
    data = read_yaml(path)
    if not isinstance(data, dict) or "geometry" not in data:
        raise ConfigError(f"{path}: a geometry file must hold a geometry: section")
    overlay = data.get(section)
    if overlay is None:
        return base
    if section == "geometry":
        checked = {"geometry": dict(overlay)}
        try:
            validate_config(checked)
        except ConfigError as exc:
            raise ConfigError(f"{path}: {exc}") from None
        return checked["geometry"]
    base.update(overlay)
    return base
