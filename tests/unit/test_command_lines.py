"""Every command line refuses abbreviated options (argparse ``allow_abbrev=False``): without
it ``los_graph --kill 3`` was taken as ``--kill-observer-at 3``, and a new option could change
what an old abbreviation means."""

import argparse
import ast
import importlib
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ["los_interfaces_py", "los_target_sim", "los_robot_sim", "los_observer"]
PARSER_CALLS = {"ArgumentParser", "OneLineParser", "OneLineArgumentParser", "add_parser"}


def console_scripts() -> dict[str, str]:
    """Every console entry point of the four packages' setup.py: name -> module."""
    scripts = {}
    for package in PACKAGES:
        text = (ROOT / package / "setup.py").read_text()
        for name, module in re.findall(r"'(\w+) = ([\w.]+):\w+'", text):
            scripts[name] = module
    return scripts


def parsers_of_entry_points() -> dict[str, argparse.ArgumentParser]:
    """The parser of every entry point whose module builds one (``build_parser``)."""
    found = {}
    for name, module in sorted(console_scripts().items()):
        build = getattr(importlib.import_module(module), "build_parser", None)
        if build is not None:
            found[name] = build()
    return found


def with_subparsers(parser: argparse.ArgumentParser) -> list[argparse.ArgumentParser]:
    """The parser and, recursively, those of its subcommands (los_bag record, play, ...)."""
    found = [parser]
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                found += with_subparsers(sub)
    return found


def positional_fill(parser: argparse.ArgumentParser) -> list[str]:
    """A value for each required positional argument (the option is what is under test)."""
    return [
        "x"
        for action in parser._actions
        if not action.option_strings
        and not isinstance(action, argparse._SubParsersAction)
        and action.nargs in (None, 1, "+")
    ]


def test_the_entry_points_with_options_are_found():
    names = set(parsers_of_entry_points())
    assert {"los_graph", "los_evaluate", "los_sweep", "los_offline_sim", "los_bag"} <= names
    assert {"los_bag_report", "los_bench_observer", "los_bench_latency"} <= names
    assert {"los_bench_rate", "los_bench_scale"} <= names


@pytest.mark.parametrize("name", sorted(parsers_of_entry_points()))
def test_every_entry_point_refuses_an_abbreviated_option(name):
    for parser in with_subparsers(parsers_of_entry_points()[name]):
        assert parser.allow_abbrev is False, f"{parser.prog}: allow_abbrev is not False"
        longs = [
            option
            for action in parser._actions
            for option in action.option_strings
            if option.startswith("--") and len(option) > 4 and option != "--help"
        ]
        for option in longs:
            prefix = option[:-1]
            if any(other.startswith(prefix) and other != option for other in longs):
                continue  # ambiguous anyway
            _, extra = parser.parse_known_args([*positional_fill(parser), prefix])
            assert extra == [prefix], f"{parser.prog} took {prefix} for {option}"


def test_los_graph_kill_is_not_kill_observer_at(capsys):
    from los_observer.bringup import launcher

    with pytest.raises(SystemExit) as stop:
        launcher.build_parser().parse_args(["6.4", "--kill", "3"])
    assert stop.value.code == 2
    assert "unrecognized arguments: --kill 3" in capsys.readouterr().err
    args = launcher.build_parser().parse_args(["6.4", "--kill-observer-at", "3"])
    assert args.kill_observer_at == 3.0


def test_every_argument_parser_of_the_packages_sets_allow_abbrev_false():
    """Also the parsers no entry point's build_parser reaches: every ArgumentParser(...),
    OneLineParser(...), OneLineArgumentParser(...) and add_parser(...) call."""
    calls = 0
    for package in PACKAGES:
        for source in sorted((ROOT / package / package).rglob("*.py")):
            for node in ast.walk(ast.parse(source.read_text(), str(source))):
                if not isinstance(node, ast.Call):
                    continue
                func = node.func
                called = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
                if called not in PARSER_CALLS:
                    continue
                calls += 1
                refuses = any(
                    k.arg == "allow_abbrev"
                    and isinstance(k.value, ast.Constant)
                    and k.value.value is False
                    for k in node.keywords
                )
                assert refuses, f"{source.relative_to(ROOT)}:{node.lineno}: allow_abbrev=False"
    assert calls >= 13
