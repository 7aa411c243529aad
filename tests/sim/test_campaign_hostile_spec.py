"""Issue 28, item 6: a hostile campaign SPEC is refused fast, as ``file: key: reason`` and exit 2,
never a traceback (RecursionError, OverflowError, a bare ValueError) or minutes of parsing."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from rps_gcs.config import ConfigError
from rps_sim.campaign import run as _run  # noqa: F401  imported here, not inside the timing
from rps_sim.campaign.spec import load_spec
from rps_sim.cli import main

CASE2 = Path(__file__).resolve().parents[2] / "configs" / "case2.toml"
TIE_KEY = 'tie."link.uplink_delay_s"'


def spec_with(tmp_path: Path, axis: str, tie: str | None = None) -> Path:
    text = f'base = "{CASE2}"\nset = ["sim.duration_s=2"]\n[[axis]]\nkey = "x"\n{axis}\n'
    if tie is not None:
        text += f'[tie]\n"link.uplink_delay_s" = "{tie}"\n'
    p = tmp_path / "spec.toml"
    p.write_text(text)
    return p


def refused(spec: Path, capsys, key: str, reason: str, within_s: float = 10.0) -> None:
    """The command line's answer: exit 2, one line naming the file, the key and the reason, fast
    (10 s: generous on a loaded 2-core machine; the 10 MB spec used to take 27 s)."""
    t0 = time.perf_counter()
    assert main(["campaign", str(spec), "--out", str(spec.parent / "out")]) == 2
    assert time.perf_counter() - t0 < within_s
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{spec}: {key}: " in err[0] and reason in err[0], err
    assert not (spec.parent / "out" / "parts").exists()


@pytest.mark.parametrize("depth", [40, 900, 5000])
def test_deeply_nested_parentheses_are_refused(tmp_path, capsys, depth):
    spec = spec_with(tmp_path, "values = [0.1]", "(" * depth + "x" + ")" * depth)
    refused(spec, capsys, TIE_KEY, "characters: at most" if depth * 2 > 500 else "nested more than")


def test_a_long_chain_of_signs_is_refused(tmp_path, capsys):
    refused(spec_with(tmp_path, "values = [0.1]", "-" * 200 + "x"), capsys, TIE_KEY, "nested more than")


def test_a_huge_integer_in_a_template_is_refused(tmp_path, capsys):
    spec = spec_with(tmp_path, "values = [0.1]", "delay {" + "9" * 400 + "}ms")
    refused(spec, capsys, TIE_KEY, "at most 24")


def test_a_template_whose_value_overflows_is_refused(tmp_path, capsys):
    spec = spec_with(tmp_path, "values = [1e15]", "delay {x * x * x}ms")
    refused(spec, capsys, TIE_KEY, "out of range")


@pytest.mark.parametrize("digits", [30, 5000])
def test_a_long_literal_in_a_tie_is_refused(tmp_path, capsys, digits):
    refused(spec_with(tmp_path, "values = [0.1]", "x + 0." + "1" * digits), capsys, TIE_KEY,
            "characters: at most" if digits > 500 else "at most 24")


def test_a_5000_digit_integer_in_the_toml_is_refused_with_the_file(tmp_path, capsys):
    refused(spec_with(tmp_path, "values = [" + "5" * 5000 + "]"), capsys, "<file>", "a number too long")


@pytest.mark.parametrize("axis, key", [("values = [1e300]", "axis.0.values"), ("values = [inf]", "axis.0.values"),
                                       ("values = [nan]", "axis.0.values"),
                                       ("start = 0.1\nstop = inf\nnum = 3", "axis.0.stop"),
                                       ('distribution = "uniform"\nlow = -inf\nhigh = 1.0', "axis.0.low")])
def test_values_out_of_range_are_refused(tmp_path, axis, key):
    with pytest.raises(ConfigError) as err:
        load_spec(spec_with(tmp_path, axis, "x"))
    assert err.value.reason and err.value.key.replace("[", ".").replace("]", "").startswith(key), err.value


def test_a_10_mb_spec_is_refused_before_it_is_parsed(tmp_path, capsys):
    spec = spec_with(tmp_path, "values = [0.1]", "x" + " + x" * 2_500_000)
    assert spec.stat().st_size > 10e6
    refused(spec, capsys, "<file>", "bytes: a campaign spec may have at most")  # was 27 s, 720 MiB


def test_a_tie_longer_than_a_line_is_refused(tmp_path, capsys):
    refused(spec_with(tmp_path, "values = [0.1]", "x" + " + x" * 2000), capsys, TIE_KEY, "characters: at most 500")


def test_a_reasonable_tie_still_works(tmp_path):
    loaded = load_spec(spec_with(tmp_path, "values = [0.2, 0.4]", "((x / 2) + -(-0.001)) * 1.0"))
    assert loaded.ties["link.uplink_delay_s"].evaluate({"x": 0.4}) == 0.201


def test_a_grid_of_more_than_1000_listed_values_is_refused_before_checking_each(tmp_path):
    """Each listed value is checked against the base case (milliseconds each): a long list is
    refused first; more points come from start/stop/num."""
    t0 = time.perf_counter()
    with pytest.raises(ConfigError) as err:
        load_spec(spec_with(tmp_path, "values = [" + ", ".join(["0.1"] * 1001) + "]", "x"))
    assert err.value.key.startswith("axis") and "1000" in err.value.reason, err.value
    assert time.perf_counter() - t0 < 10.0
