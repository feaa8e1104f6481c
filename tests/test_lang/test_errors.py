"""Golden diagnostics: each bad model in tests/golden gives exactly the text next to it.

Every ``NAME.ha`` holds one mistake; ``NAME.txt`` is the full rendered diagnostic
(``file:line:col: error: message``, the source line, the caret, the hint). To accept
changed messages after reviewing them, run ``UPDATE_GOLDEN=1 pytest tests/test_lang/test_errors.py``.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

import lang
from hybrid.errors import DslError, DslNameError, DslSyntaxError, DslTypeError, ParameterError
from hybrid.source import render_error

GOLDEN = Path(__file__).resolve().parent.parent / "golden"
CASES = sorted(GOLDEN.glob("*.ha"))


def _diagnostic(path: Path) -> tuple[DslError, str]:
    text = path.read_text(encoding="utf-8")
    with pytest.raises(DslError) as info:
        lang.parse(text, path.name)
    return info.value, render_error(info.value, text)


def test_corpus_is_large() -> None:
    """The corpus has at least 30 bad models, each with its expected text."""
    assert len(CASES) >= 30
    missing = [
        p.name for p in CASES if not p.with_suffix(".txt").exists() and not os.environ.get("UPDATE_GOLDEN")
    ]
    assert not missing


@pytest.mark.parametrize("path", CASES, ids=lambda p: p.stem)
def test_golden_diagnostic(path: Path) -> None:
    """The model fails with a DslError whose rendering matches the golden text exactly."""
    error, rendered = _diagnostic(path)
    expected_path = path.with_suffix(".txt")
    if os.environ.get("UPDATE_GOLDEN"):
        expected_path.write_text(rendered + "\n", encoding="utf-8")
    assert rendered == expected_path.read_text(encoding="utf-8").rstrip("\n")
    assert error.span is not None, "every diagnostic points at the text"
    assert rendered.startswith(f"{path.name}:{error.span.line}:{error.span.col}: error: ")


@pytest.mark.parametrize(
    ("prefix", "kind"),
    [
        ("syntax_", DslSyntaxError),
        ("duplicate_", DslNameError),
        ("unknown_", DslNameError),
        ("int_", DslTypeError),
    ],
)
def test_error_classes(prefix: str, kind: type[DslError]) -> None:
    """Syntax mistakes are DslSyntaxError, name mistakes DslNameError, type mistakes DslTypeError."""
    cases = [p for p in CASES if p.stem.startswith(prefix)]
    assert cases
    for path in cases:
        error, _ = _diagnostic(path)
        assert isinstance(error, kind), path.name


def test_syntax_error_is_also_a_syntax_error() -> None:
    """DslSyntaxError dual-inherits from SyntaxError, as pysmt's does."""
    with pytest.raises(SyntaxError):
        lang.parse("automaton {")


def test_unknown_parameter_lists_constants() -> None:
    """An override for an unknown constant names the constants the model has."""
    text = "const N = 2\nconst gain = 1\nautomaton A { initial mode M {} }\n"
    with pytest.raises(ParameterError, match="unknown parameter 'M'") as info:
        lang.parse(text, params={"M": "3"})
    assert info.value.hint is not None and "N, gain" in info.value.hint


@pytest.mark.parametrize("value", ["abc", "1e", "2 + 3", "__import__('os')", "", "1/0", "0x10"])
def test_unparsable_parameter_value(value: str) -> None:
    """An override value that is not a number or bool literal is a ParameterError."""
    with pytest.raises(ParameterError, match="bad value"):
        lang.parse("const N = 2\nautomaton A { initial mode M {} }\n", params={"N": value})


def test_parameter_of_the_wrong_kind() -> None:
    """A bool constant cannot be overridden by a number, nor a number by a bool."""
    text = "const on = true\nconst N = 1\nautomaton A { initial mode M {} }\n"
    with pytest.raises(ParameterError, match="must be true or false"):
        lang.parse(text, params={"on": "1"})
    with pytest.raises(ParameterError, match="must be a number"):
        lang.parse(text, params={"N": True})


def test_undecodable_file(tmp_path: Path) -> None:
    """A file that is not UTF-8 is a DslSyntaxError with its line, not a UnicodeDecodeError."""
    path = tmp_path / "bad.ha"
    path.write_bytes(b"automaton A {\n  initial mode M {} // caf\xe9\n}\n")
    with pytest.raises(DslSyntaxError, match="not valid UTF-8") as info:
        lang.load(path)
    assert info.value.span is not None and info.value.span.line == 2


def test_byte_order_mark_is_accepted(tmp_path: Path) -> None:
    """A UTF-8 byte order mark at the start of a file is ignored."""
    path = tmp_path / "bom.ha"
    path.write_bytes(b"\xef\xbb\xbfautomaton A { initial mode M {} }\n")
    assert lang.load(path).automata[0].name == "A"


def test_deep_parentheses_are_a_clean_error() -> None:
    """Ten thousand nested parentheses give a DslSyntaxError, never a RecursionError."""
    for text in ("const a = " + "(" * 10000 + "1" + ")" * 10000, "const a = " + "(" * 10000):
        with pytest.raises(DslSyntaxError, match="nested more than"):
            lang.parse(text)


@pytest.mark.parametrize(
    "text",
    [
        "const a = " + "- " * 10000 + "1",
        "const a = " + "not " * 10000 + "true",
        "const a = 1" + " + 1" * 10000,
        "const a = 2" + " ^ 2" * 10000,
        "const a = " + "if true then 1 else " * 3000 + "1",
    ],
    ids=["minus", "not", "sum", "power", "ite"],
)
def test_deep_operator_chains_are_a_clean_error(text: str) -> None:
    """Long chains of operators are rejected before any recursive walk could overflow."""
    with pytest.raises(DslSyntaxError, match="nested more than"):
        lang.parse(text)
