"""Every option of every command line says what it is and what it is when not given, and every
--set says its grammar with an example that works (issue 31: `rps-gcs --help` showed --set with
no help, `rps-ident tlog --help` described none of its options). The parsers are the ones the
real main() builds: parse_args is stopped the moment it is called."""

from __future__ import annotations

import argparse
import importlib
import re

import pytest

# (command, module of its main, argv that reaches each parser it builds)
COMMANDS = [
    ("rps-gcs", "rps_gcs.cli", [[]]),
    ("rps-ident", "rps_gcs.ident.cli", [[]]),
    ("rps-emu", "rps_vehicle_emu.emu.cli", [[]]),
    ("rps-netem", "rps_vehicle_emu.link.cli", [[]]),
    ("rps-sim", "rps_sim.cli", [[], ["margin"], ["campaign"], ["plot"]]),
]


class _Built(Exception):
    def __init__(self, parser: argparse.ArgumentParser):
        self.parser = parser


def _parsers(monkeypatch) -> dict[str, argparse.ArgumentParser]:
    """Every parser and sub-parser of every command, by its prog ("rps-ident tlog")."""
    def stop(self, *args, **kwargs):
        raise _Built(self)

    monkeypatch.setattr(argparse.ArgumentParser, "parse_args", stop)
    found: dict[str, argparse.ArgumentParser] = {}
    for _, module, argvs in COMMANDS:
        main = importlib.import_module(module).main
        for argv in argvs:
            with pytest.raises(_Built) as built:
                main(argv)
            stack = [built.value.parser]
            while stack:
                p = stack.pop()
                found[p.prog] = p
                stack += [sub for a in p._actions if isinstance(a, argparse._SubParsersAction)
                          for sub in a.choices.values()]
    return found


def _options(parser: argparse.ArgumentParser):
    return [a for a in parser._actions if not isinstance(a, (argparse._HelpAction, argparse._SubParsersAction))]


def test_every_command_line_is_found(monkeypatch):
    progs = set(_parsers(monkeypatch))
    assert {"rps-gcs", "rps-ident fly", "rps-ident tlog", "rps-emu", "rps-netem", "rps-sim", "rps-sim margin",
            "rps-sim campaign", "rps-sim plot"} <= progs, progs


def test_every_option_has_help_and_says_its_default(monkeypatch):
    missing, no_default = [], []
    for prog, parser in _parsers(monkeypatch).items():
        for a in _options(parser):
            name = f"{prog} {a.option_strings[0] if a.option_strings else a.dest}"
            if not a.help or a.help == argparse.SUPPRESS:
                missing.append(name)
            elif not (a.default is None or a.default is False or a.default == [] or a.required
                      or "default" in a.help):
                no_default.append(name)
    assert missing == [], f"options without help: {missing}"
    assert no_default == [], f"options with a default their help does not say: {no_default}"


def test_ident_tlog_help_describes_each_option(monkeypatch, capsys):
    from rps_gcs.ident.cli import main

    with pytest.raises(SystemExit):
        main(["tlog", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    for part in ("--station-sysid SYSID the MAVLink system id (1-255)", "(default 255)",
                 "--profile-out PATH the airframe profile to write", "(default airframe)"):
        assert part in text, text


def _loader(prog: str):
    """The config loader and the packaged file a command's --set applies to."""
    from rps_gcs.config.gcs import load_gcs_config
    from rps_gcs.config.packaged import SIM_PACKAGE, STATION_PACKAGE, VEHICLE_PACKAGE, resolve_config
    from rps_sim.config import load_sim_config
    from rps_vehicle_emu.emu.config import load_emu_config

    if prog.startswith("rps-sim"):
        return load_sim_config, resolve_config(None, SIM_PACKAGE, "case2.toml", "rps-sim")
    if prog == "rps-emu":
        return load_emu_config, resolve_config(None, VEHICLE_PACKAGE, "emu.toml", "rps-emu")
    name = "gcs_arduplane.toml" if prog.startswith("rps-ident") else "gcs.toml"
    return load_gcs_config, resolve_config(None, STATION_PACKAGE, name, prog)


def test_every_set_says_its_grammar_and_its_example_works(monkeypatch):
    with_set = {prog: a for prog, p in _parsers(monkeypatch).items() for a in _options(p)
                if "--set" in a.option_strings}
    assert {"rps-gcs", "rps-ident fly", "rps-emu", "rps-sim", "rps-sim margin", "rps-sim campaign"} <= set(with_set)
    for prog, action in with_set.items():
        text = " ".join(action.help.split())
        assert action.metavar == "SECTION.KEY=VALUE", prog
        for part in ("section.key", "TOML value", "repeatable", "e.g. --set "):
            assert part in text, (prog, text)
        examples = re.findall(r"--set ([^\s;)]+)", text.partition("e.g.")[2])
        assert examples, (prog, text)
        load, path = _loader(prog)
        load(path, examples)  # the example is a working override of this command's own config
