"""Reading a configuration back from plain data: :func:`config_from_dict`, the inverse of
:meth:`Config.to_dict <taichi_mpm.config.Config.to_dict>`, setup included.

Above :mod:`taichi_mpm.config` because a setup is read by :mod:`taichi_mpm.problems.setup`.
"""
from __future__ import annotations

import math

from ..config import Config, ConfigError, Material, coerce
from .beam import BEAM
from .setup import setup_from_dict


def config_from_dict(data: object, base: Config | None = None) -> Config:
    """The inverse of :meth:`~taichi_mpm.config.Config.to_dict`: the one way a configuration is read back from
    ``summary.json``, a comparison plan or a sweep's case task.

    Generic over the fields of :class:`Config`: every scalar field is converted with
    :func:`coerce` (so a field added to ``Config``, with its enum in :data:`ENUMS`, flows
    through unchanged), ``setup`` with :func:`~taichi_mpm.problems.setup.setup_from_dict`
    (``None`` or absent: none). A field missing from ``data`` keeps ``base``'s value (default:
    ``Config()``), so files written before a field existed still read. Everything is validated
    once, together; any problem is one :class:`ConfigError`. Non-finite floats may be given as
    the strings ``"inf"``/``"-inf"`` that :func:`taichi_mpm.io.output.json_safe` writes."""
    if not isinstance(data, dict):
        raise ConfigError(f"parameters = {str(data)[:80]!r} is not valid: must be a table of "
                          "parameter names and values")
    base = Config() if base is None else base
    scalars = {k: v for k, v in data.items() if k != "setup"}
    changes: dict[str, object] = {name: coerce(name, value) for name, value in scalars.items()}
    if changes.get("material") is Material.ELASTIC and "yield_stress" not in changes:
        changes["yield_stress"] = math.inf
    if "setup" in data:  # tables of a setup as data; empty or null: the paper's beam
        changes["setup"] = setup_from_dict(data["setup"]) if data["setup"] else BEAM
    return base.replace(**changes)
