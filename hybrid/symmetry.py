"""Symmetry reduction (work in progress)."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["SymmetryInfo", "reduced_view"]


@dataclass(frozen=True, slots=True)
class SymmetryInfo:
    """Which reduction an exploration used, and why."""

    reduction: str
    reason: str
    groups: tuple[tuple[str, ...], ...] = ()


def reduced_view(network, mode_only, predicates, symmetry):  # type: ignore[no-untyped-def]
    return None
