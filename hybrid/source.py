"""Source positions and the one diagnostic renderer used by every error users see."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Span", "render_diagnostic", "render_error"]


@dataclass(frozen=True, slots=True)
class Span:
    """A region of a model file: 1-based line and column, end inclusive of the last column."""

    file: str
    line: int
    col: int
    end_line: int | None = None
    end_col: int | None = None

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.col}"


def render_diagnostic(
    text: str | None,
    span: Span | None,
    message: str,
    hint: str | None = None,
    severity: str = "error",
) -> str:
    """Render ``file:line:col: error: message``, the source line with a caret, and a hint.

    Examples
    --------
    >>> print(render_diagnostic("a -> -> b", Span("m.ha", 1, 6, 1, 7), "unexpected '->'"))
    m.ha:1:6: error: unexpected '->'
      |
    1 | a -> -> b
      |      ^^
    """
    if span is None:
        head = f"{severity}: {message}"
        return head if hint is None else f"{head}\nhint: {hint}"
    lines = [f"{span}: {severity}: {message}"]
    # Split on "\n" only, as the parser counts lines (splitlines also splits on \f, \x1c, ...).
    source_lines = [line.rstrip("\r") for line in text.split("\n")] if text is not None else []
    if 1 <= span.line <= len(source_lines):
        source = source_lines[span.line - 1].expandtabs(1)
        number = str(span.line)
        gutter = " " * len(number)
        width = 1
        if span.end_line == span.line and span.end_col is not None and span.end_col >= span.col:
            width = span.end_col - span.col + 1
        width = max(1, min(width, len(source) - span.col + 1 if len(source) >= span.col else 1))
        lines.append(f"{gutter} |")
        lines.append(f"{number} | {source}")
        lines.append(f"{gutter} | {' ' * (span.col - 1)}{'^' * width}")
    if hint is not None:
        lines.append(f"hint: {hint}")
    return "\n".join(lines)


def render_error(error: Exception, text: str | None = None) -> str:
    """Render any ``HybridError`` (or other exception) with its span and hint."""
    span = getattr(error, "span", None)
    hint = getattr(error, "hint", None)
    message = getattr(error, "message", None) or str(error)
    return render_diagnostic(text, span, message, hint)
