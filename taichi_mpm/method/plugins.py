"""Your own method members, without editing the package.

A plugin is a Python file that builds members and registers them on their axis::

    import taichi as ti
    from taichi_mpm.method.plugins import Integration, register

    @ti.func
    def my_point(X, base):   # per-axis grid coordinate of the reduced point
        return ti.floor(X) + 0.5

    register(Integration("my-rule", "shear strain at my point", shear_strain_at_centre=True,
                         shear_force_at_centre=True, reduced_point=my_point))

A material is registered the same way (``taichi_mpm.material`` adds its member type here when
it is imported; docs/materials.md)::

    from taichi_mpm.material import LinearElastic
    from taichi_mpm.method.plugins import register

    register(MyLaw("my-law", "Hooke's law with my modulus formula"))   # MyLaw(LinearElastic)

and is then chosen with ``--set material=my-law``.

``taichi-mpm run|compare|study --plugin my_rule.py`` loads it before the methods are parsed, so
``--methods standard,my-rule,bspline2+my-rule`` works. Installed packages can instead declare
an entry point in the group ``taichi_mpm.plugins`` (any object; importing its module registers
the members), loaded by :func:`load_entry_points`.
"""
from __future__ import annotations

import importlib.util
import sys
from importlib.metadata import entry_points
from pathlib import Path

from .basis import BASES, Basis
from .integration import INTEGRATIONS, Integration
from .transfer import TRANSFERS, Transfer
from .update import UPDATES, Update

_AXIS_OF_TYPE = {Basis: BASES, Integration: INTEGRATIONS, Transfer: TRANSFERS, Update: UPDATES}
_loaded: dict[str, object] = {}


class PluginError(RuntimeError):
    """A plugin file could not be loaded."""


def add_member_type(member_type: type, registry) -> None:
    """Let :func:`register` take members of ``member_type`` (and its subclasses) into
    ``registry`` (an object with ``register(member)``): the hook by which a room above this one
    (:mod:`taichi_mpm.material`) makes its members registrable from a plugin."""
    _AXIS_OF_TYPE[member_type] = registry


def register(member):
    """Register a :class:`Basis`, :class:`Integration`, :class:`Transfer` or :class:`Update`
    (or a member of a type added with :func:`add_member_type`: a material)."""
    axis = next((_AXIS_OF_TYPE[t] for t in type(member).__mro__ if t in _AXIS_OF_TYPE), None)
    if axis is None:
        raise TypeError(f"cannot register {member!r}: expected one of "
                        f"{', '.join(t.__name__ for t in _AXIS_OF_TYPE)}")
    return axis.register(member)


def load_plugin(path: str | Path) -> None:
    """Execute the plugin file at ``path`` once (it registers its members)."""
    path = Path(path)
    key = str(path.resolve())
    if key in _loaded:
        return
    if not path.is_file():
        raise PluginError(f"--plugin '{path}': no such file")
    name = f"taichi_mpm_plugin_{len(_loaded)}_{path.stem}"
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise PluginError(f"--plugin '{path}': not a Python file")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except Exception as exc:  # a user's file: report it in one line
        del sys.modules[name]
        raise PluginError(f"--plugin '{path}' failed: {type(exc).__name__}: {exc}") from None
    _loaded[key] = module


def loaded_files() -> tuple[str, ...]:
    """The resolved paths of the plugin files loaded in this process, in order."""
    return tuple(k for k in _loaded if Path(k).is_file())


def load_entry_points() -> None:
    """Import every installed ``taichi_mpm.plugins`` entry point."""
    for ep in entry_points(group="taichi_mpm.plugins"):
        if ep.value not in _loaded:
            ep.load()
            _loaded[ep.value] = ep


__all__ = ["Basis", "Integration", "PluginError", "Transfer", "Update", "add_member_type",
           "load_entry_points", "load_plugin", "loaded_files", "register"]
