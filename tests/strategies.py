"""Hypothesis strategies for random networks of automata (mode skeletons with labels)."""

from __future__ import annotations

from hypothesis import strategies as st

from hybrid.model import Automaton, Edge, Mode, Network

LABELS = ("a", "b", "c", "d")


@st.composite
def automata(draw: st.DrawFn, name: str, max_modes: int = 4, max_edges: int = 6) -> Automaton:
    """A random automaton: 1..max_modes modes, random edges with shared or private labels."""
    count = draw(st.integers(1, max_modes))
    modes = tuple(Mode(f"m{i}") for i in range(count))
    names = [m.name for m in modes]
    edges = tuple(
        Edge(
            draw(st.sampled_from(names)),
            draw(st.sampled_from(names)),
            label=draw(st.sampled_from((None, *LABELS))),
        )
        for _ in range(draw(st.integers(0, max_edges)))
    )
    return Automaton(name, (), modes, edges, draw(st.sampled_from(names)))


@st.composite
def networks(draw: st.DrawFn, max_automata: int = 4) -> Network:
    """A random network of 1..max_automata random automata."""
    count = draw(st.integers(1, max_automata))
    return Network(tuple(draw(automata(f"p{i}")) for i in range(count)))
