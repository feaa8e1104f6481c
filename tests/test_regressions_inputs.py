"""Regressions found by hostile inputs: user mistakes must give a message and the right exit code."""

from __future__ import annotations

from pathlib import Path

import pytest

from hybrid.cli import main

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
THERMOSTAT = str(EXAMPLES / "thermostat.ha")

SQRT_NEGATIVE = """automaton A {
  var x: real = -1
  initial mode M { flow x' = sqrt(x) }
}
check reachable x > 5 within 2
"""


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    """Run ``hybrid argv...`` in process and return (exit code, stdout, stderr)."""
    with pytest.raises(SystemExit) as stop:
        main(list(argv))
    out, err = capsys.readouterr()
    return int(stop.value.code or 0), out, err


def write(tmp_path: Path, text: str, name: str = "model.ha") -> str:
    """Write a model file and return its path."""
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return str(path)


def test_simulate_sqrt_of_a_negative_is_a_message(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """A flow that takes sqrt of a negative value at t = 0 is reported, not a traceback."""
    code, _, err = run(capsys, "simulate", write(tmp_path, SQRT_NEGATIVE), "--until", "1")
    assert code == 2
    assert "internal error" not in err and "Traceback" not in err
    assert "math domain error" in err


def test_check_sqrt_of_a_negative_is_not_an_internal_error(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """BMC's numerical replay of a flow without closed form must not crash on a domain error."""
    code, out, err = run(capsys, "check", write(tmp_path, SQRT_NEGATIVE))
    assert code in (5, 10)
    assert "internal error" not in err
    assert "reachable_5" in out


@pytest.mark.parametrize("command", ["compile", "check", "simulate"])
def test_unwritable_out_is_bad_usage(capsys: pytest.CaptureFixture[str], tmp_path: Path, command: str) -> None:
    """--out into a missing directory is a user mistake (exit 2) naming the path."""
    target = str(tmp_path / "missing" / "out.txt")
    code, _, err = run(capsys, command, THERMOSTAT, "--out", target)
    assert code == 2
    assert "internal error" not in err
    assert target in err


@pytest.mark.parametrize("option", ["--trace-out", None])
def test_unwritable_trace_out_and_dot_are_bad_usage(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, option: str | None
) -> None:
    """--trace-out (check) and --dot (compile) into a missing directory exit 2."""
    target = str(tmp_path / "missing" / "file")
    if option is None:
        code, _, err = run(capsys, "compile", THERMOSTAT, "--dot", target)
    else:
        code, _, err = run(capsys, "check", THERMOSTAT, "--property", "turns_on", option, target)
    assert code == 2
    assert "internal error" not in err
    assert target in err


@pytest.mark.parametrize("name", ["figure.bmp", "missing/figure.png"])
def test_bad_plot_path_is_bad_usage(capsys: pytest.CaptureFixture[str], tmp_path: Path, name: str) -> None:
    """--plot to an unknown format or a missing directory exits 2 with a message."""
    target = str(tmp_path / name)
    code, _, err = run(capsys, "simulate", THERMOSTAT, "--until", "1", "--plot", target)
    assert code == 2
    assert "internal error" not in err
    assert target in err
