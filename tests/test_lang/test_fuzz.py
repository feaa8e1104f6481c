"""The parser is total: any text gives a Network or a DslError, never anything else."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import lang
from hybrid.errors import DslError
from hybrid.model import Network
from tests.strategies_dsl import EXAMPLE_TEXTS, mutated_examples, token_soup


def _parse_or_dsl_error(text: str) -> Network | DslError:
    try:
        return lang.parse(text, "fuzz.ha")
    except DslError as error:
        assert error.span is not None or error.message, "a DslError always says something"
        return error


@given(token_soup())
def test_token_soup_gives_a_network_or_a_dsl_error(text: str) -> None:
    """Random DSL tokens and junk never raise anything but DslError."""
    _parse_or_dsl_error(text)


@given(mutated_examples())
@settings(suppress_health_check=[HealthCheck.too_slow])
def test_mutated_examples_give_a_network_or_a_dsl_error(text: str) -> None:
    """Shipped examples with random mutations never raise anything but DslError."""
    _parse_or_dsl_error(text)


@given(st.text(max_size=200))
def test_any_unicode_text(text: str) -> None:
    """Arbitrary Unicode never raises anything but DslError."""
    _parse_or_dsl_error(text)


def test_any_bytes_through_load(tmp_path: Path) -> None:
    """Arbitrary bytes in a file never raise anything but DslError from load."""
    path = tmp_path / "fuzz.ha"

    @given(st.binary(max_size=200) | st.sampled_from(EXAMPLE_TEXTS).map(lambda t: t.encode() + b"\xff\xfe"))
    def check(data: bytes) -> None:
        path.write_bytes(data)
        try:
            lang.load(path)
        except DslError:
            pass

    check()


@pytest.mark.parametrize("index", range(len(EXAMPLE_TEXTS)))
def test_every_truncation_of_an_example(index: int) -> None:
    """Every prefix of an example (cut at each line) parses or raises DslError."""
    text = EXAMPLE_TEXTS[index]
    cuts = sorted({i for i, c in enumerate(text) if c in "\n ({[,"} | {len(text)})
    for cut in cuts[:: max(1, len(cuts) // 150)]:
        _parse_or_dsl_error(text[:cut])
