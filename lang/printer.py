"""Write a Network back as DSL text."""

from __future__ import annotations

from hybrid.model import Network

__all__ = ["dump"]


def dump(network: Network) -> str:
    """Return DSL text that parses back to ``network``."""
    raise NotImplementedError
