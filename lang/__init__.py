"""Read and write the textual DSL of hybrid-automata models (``.ha`` files).

``parse`` and ``load`` turn text into a ``hybrid.model.Network``; ``dump`` writes one
back, so that ``parse(dump(n)) == n``. docs/language.md describes the language and
docs/errors.md the errors it reports.
"""

from __future__ import annotations

from collections.abc import Mapping as _Mapping
from fractions import Fraction as _Fraction
from os import PathLike as _PathLike

from hybrid.errors import DslSyntaxError as _DslSyntaxError
from hybrid.model import Network as _Network
from hybrid.source import Span as _Span
from lang.parser import parse_syntax as _parse_syntax
from lang.printer import dump
from lang.resolve import resolve as _resolve

__all__ = ["dump", "load", "parse"]

_ParamValues = _Mapping[str, "str | _Fraction | bool"]


def parse(text: str, filename: str = "<string>", params: _ParamValues | None = None) -> _Network:
    """Parse model text into a Network, overriding constants with ``params``.

    Parameters
    ----------
    text : the model, in the DSL (docs/language.md).
    filename : the name used in error messages and ``Network.source``.
    params : constant overrides, ``{"N": "8"}``; a value is a DSL number or bool literal
        (as typed on the command line) or a ``Fraction``/``bool``.

    Raises
    ------
    DslSyntaxError, DslNameError, DslTypeError
        The text is not a valid model; the error carries a Span and often a hint.
    ParameterError
        ``params`` names an unknown constant or has a value that does not parse.

    Examples
    --------
    >>> net = parse("automaton A { var x: real = 0  initial mode M { flow x' = 1 } }")
    >>> net.automata[0].modes[0].flows[0].variable
    'A.x'
    """
    module = _parse_syntax(text, filename)
    return _resolve(module, params)


def load(path: str | _PathLike[str], params: _ParamValues | None = None) -> _Network:
    """Read a model file (UTF-8) and parse it; see ``parse``.

    Raises
    ------
    DslSyntaxError
        Also when the file is not valid UTF-8.
    OSError
        The file cannot be read.
    """
    filename = str(path)
    with open(path, "rb") as handle:
        data = handle.read()
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as error:
        before = data[: error.start]
        line = before.count(b"\n") + 1
        col = len(before) - (before.rfind(b"\n") + 1) + 1
        msg = f"the file is not valid UTF-8: byte 0x{data[error.start]:02x} at line {line} cannot be decoded"
        raise _DslSyntaxError(msg, _Span(filename, line, col), hint="save the file as UTF-8") from None
    if text.startswith("\ufeff"):
        text = text[1:]
    return parse(text, filename, params)
