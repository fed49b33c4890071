"""One axis of the method space: an ordered registry of named members.

Every axis (basis, update order, velocity transfer, integration rule) is an
:class:`Axis` holding frozen, hashable members. A member is passed to the kernels
as a ``ti.template()`` argument and read with ``ti.static``, so each combination
compiles to its own lean kernel. Labels are unique across all axes, which is
what lets a method be spelled as its non-default labels joined by ``+``. A registry made with
``method_axis=False`` (the materials, :mod:`taichi_mpm.material`) keeps its labels to itself.
"""
from __future__ import annotations

from collections.abc import Iterator
from typing import Generic, TypeVar

from ..config import suggest

M = TypeVar("M")

_ALL_LABELS: dict[str, str] = {}  # label -> axis name, across every axis


class Axis(Generic[M]):
    """Members of one axis in registration order; the first registered is the default."""

    def __init__(self, name: str, noun: str | None = None, method_axis: bool = True) -> None:
        self.name = name
        self.noun = noun or name  # what one member is called in messages
        # False: a registry of members that are not part of a method string (the materials,
        # taichi_mpm.material), whose labels are unique among themselves only
        self.method_axis = method_axis
        self._members: dict[str, M] = {}

    def register(self, member: M) -> M:
        """Add ``member`` (its ``label`` must be new on every axis); returns it."""
        label = member.label  # type: ignore[attr-defined]
        if not self.method_axis and label in self._members:
            raise ValueError(f"{self.name} '{label}' is already registered; labels must be unique")
        if self.method_axis and label in _ALL_LABELS:
            raise ValueError(f"{self.name} '{label}' is already a {_ALL_LABELS[label]} label; "
                             "labels must be unique across all axes")
        if "+" in label or "," in label or not label:
            raise ValueError(f"{self.name} label '{label}' must be non-empty, without '+' or ','")
        if self.method_axis:
            _ALL_LABELS[label] = self.name
        self._members[label] = member
        return member

    @property
    def default(self) -> M:
        """The first member registered."""
        return next(iter(self._members.values()))

    def labels(self) -> list[str]:
        """Labels in registration order."""
        return list(self._members)

    def __iter__(self) -> Iterator[M]:
        return iter(list(self._members.values()))

    def __contains__(self, label: object) -> bool:
        return label in self._members

    def __len__(self) -> int:
        return len(self._members)

    def from_label(self, label: str) -> M:
        """The member named ``label``; a one-line error naming the axis and the choices."""
        if label in self._members:
            return self._members[label]

        raise ValueError(f"unknown {self.noun} '{label}'{suggest(label, self._members)}: must be "
                         f"one of {', '.join(self._members)} (the {self.name} axis)")


def axis_of(label: str) -> str | None:
    """The name of the axis that has a member ``label``, or None."""
    return _ALL_LABELS.get(label)
