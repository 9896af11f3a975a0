"""Every command-line option is documented: each option of every ``pus6`` subcommand (walked in
the parsers :func:`pus6.cli.main.build_parser` builds, plugins included), of ``python -m viewer``,
of ``./run main`` and of ``./run study`` (its ``--help``, which lists every study's options) appears
in README.md or docs/*.md in a paragraph naming its command or in a section whose heading names it.
A new option without documentation fails here, naming the command and the option.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from pus6.cli.main import build_parser

REPO = Path(__file__).resolve().parent.parent


def _sections() -> list[tuple[str, str]]:
    """(heading, body) of every section of README.md and docs/*.md (split at each heading line)."""
    sections = []
    for path in [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]:
        parts = re.split(r"^(#{1,6} .*)$", path.read_text(), flags=re.MULTILINE)
        sections.append(("", parts[0]))
        sections.extend(zip(parts[1::2], parts[2::2]))
    return sections


SECTIONS = _sections()


def documented(option: str, command: str) -> bool:
    """True if ``option`` appears in a paragraph that names ``command`` or in a section headed by it."""
    pattern = re.compile(re.escape(option) + r"(?![\w-])")
    for heading, body in SECTIONS:
        if command in heading and pattern.search(body):
            return True
        if any(command in block and pattern.search(block) for block in re.split(r"\n\s*\n", body)):
            return True
    return False


def _options(parser: argparse.ArgumentParser, command: str) -> Iterator[tuple[str, str]]:
    """(command, long option) of ``parser`` and of its subcommands, ``--help`` left out."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, subparser in action.choices.items():
                yield from _options(subparser, f"{command} {name}")
        yield from ((command, option) for option in action.option_strings
                    if option.startswith("--") and option != "--help")


def _viewer_parser() -> argparse.ArgumentParser:
    from viewer.cli import add_view_arguments  # viser: optional (pus6[viewer])

    parser = argparse.ArgumentParser(prog="python -m viewer")
    add_view_arguments(parser)
    return parser


def _study_options() -> list[tuple[str, str]]:
    """The options ``./run study --help`` lists (its own and every study's)."""
    done = subprocess.run([sys.executable, str(REPO / "studies" / "run_study.py"), "--help"],
                          capture_output=True, text=True, timeout=120, check=True)
    return [("./run study", option)
            for option in sorted(set(re.findall(r"(?<![\w-])--[a-z][a-z-]*", done.stdout)) - {"--help"})]


def _run_script_options() -> list[tuple[str, str]]:
    """The options of ``./run main`` (the one task of the run script that reads an option itself)."""
    text = (REPO / "run").read_text()
    main = text[text.index("    main)"):text.index("    fmu)")]
    return [("./run main", option) for option in sorted(set(re.findall(r'"(--[a-z][a-z-]*)"', main)))]


def test_the_walk_finds_the_options():
    found = set(_options(build_parser(), "pus6"))
    assert {("pus6 run", "--duration"), ("pus6 tune", "--seed"), ("pus6 inverse-dynamics", "--euler-rates"),
            ("pus6", "--version")} <= found
    assert ("./run study", "--render-only") in _study_options() and ("./run main", "--python") in _run_script_options()


def test_documented_needs_the_command_near_the_option():
    assert documented("--euler-rates", "pus6 inverse-dynamics")
    assert not documented("--euler-rates", "pus6 meshes")
    assert not documented("--no-such-option", "pus6 run")


@pytest.mark.parametrize("source", ["pus6", "python -m viewer", "./run"])
def test_every_option_is_documented(source):
    if source == "pus6":
        options = list(_options(build_parser(), "pus6"))
    elif source == "python -m viewer":
        options = list(_options(_viewer_parser(), "python -m viewer"))
    else:
        options = _study_options() + _run_script_options()
    missing = [f"{command} {option}" for command, option in options if not documented(option, command)]
    assert not missing, f"options documented nowhere in README.md or docs/*.md: {', '.join(missing)}"
