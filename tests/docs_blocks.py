"""The fenced code blocks of README.md and docs/*.md, and how tests/test_docs.py runs them.

A small collector of our own rather than Sybil or pytest-codeblocks: both run a Python block with
``exec`` inside the test process (a block here must run in a fresh interpreter, as a user pastes it
into a file), neither runs shell blocks with ``bash -e`` inside a prepared folder, and neither
requires a reason on a skip marker. What this module does:

* :func:`read_blocks` finds every fenced block (```` ```lang ````) of a Markdown file. A command block
  (``bash``, ``sh``, ``shell``, ``console``) or a ``python`` block is to be run; a data block
  (``toml``, ``text``, ...) is not, and a ``text`` block must not hide a command line. A fence without
  a language, an unknown language, an unclosed fence or a bad marker is a :class:`DocsError`.
* A block that may not run in a test (a long study, a browser to wait for, another operating
  system) carries a marker on the line before it: ``<!-- docs-test: skip — reason -->``. The reason
  is required.
* :func:`shadow_tree` makes a working folder whose entries are links to the repository's files,
  except the output folders (``results/``, ``build/``), so a block runs as written from the
  repository root while everything it writes lands in the temporary folder.
* :func:`run_block` runs a command block with ``bash -e`` (a ``console`` block: its ``$ `` lines)
  and a Python block with the virtual environment's interpreter, in that folder, with the
  environment's ``bin/`` first on ``PATH``.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
#: Fence languages whose blocks are commands, run with ``bash -e``.
COMMAND_LANGUAGES = frozenset({"bash", "sh", "shell", "console"})
#: Fence languages whose blocks are programs, run with a fresh interpreter of the environment.
PYTHON_LANGUAGES = frozenset({"python"})
#: Fence languages of blocks that are not run: examples of files, trees, output samples.
DATA_LANGUAGES = frozenset({"text", "toml", "json", "csv", "c", "xml", "yaml", "ini", "cmake"})
#: Entries of the repository root not linked into a working folder: where commands write.
OUTPUT_FOLDERS = frozenset({"results", "build", ".git"})
#: Entries of the repository a block's folder does not link: the package, which blocks import from the
#: installed (editable) pus6 at its real path. numba keys its on-disk cache by the path of each source
#: file, so pus6 imported through a link compiled every kernel again in every page's blocks (90-100 s a page).
NOT_LINKED = frozenset({"pus6"})
#: A line of a ``text`` block that reads as a command to type (a synopsis with ``[...]`` does not).
_COMMAND_LINE = re.compile(r"^\s*(\$ |\./run |\.venv/bin/|python3? \S+\.py|pus6 (run|view|sweep|tune|workspace|inverse-dynamics|meshes)\s(?!.*\[))")
_FENCE = re.compile(r"^\s{0,3}(```+)\s*([^\s`]*)\s*$")
_MARKER = re.compile(r"^\s*<!--\s*docs-test:(?P<body>.*?)-->\s*$")
_MARKER_BODY = re.compile(r"^\s*(?P<verb>[a-z-]+)\s*(?:[—–:-]+\s*(?P<reason>.*?))?\s*$")
#: Time allowed to one block (s).
BLOCK_TIMEOUT = 600


class DocsError(ValueError):
    """A Markdown file whose blocks cannot be collected as they are (the message names file and line)."""


@dataclass(frozen=True)
class Block:
    """One fenced block of a Markdown file.

    Attributes
    ----------
    path : Path
        The Markdown file.
    line : int
        Line number of the opening fence (1-based).
    language : str
        The fence's language.
    code : str
        The block's text, without the fences.
    skip : str or None
        The reason of its ``docs-test: skip`` marker, or None when it is to be run.
    """

    path: Path
    line: int
    language: str
    code: str
    skip: str | None = None

    @property
    def runnable(self) -> bool:
        """Whether the block is a command or a Python block."""
        return self.language in COMMAND_LANGUAGES | PYTHON_LANGUAGES

    def where(self) -> str:
        """``file:line`` of the opening fence, the file relative to the repository when inside it."""
        path = self.path.relative_to(ROOT) if self.path.is_relative_to(ROOT) else self.path
        return f"{path}:{self.line}"


def _marker_reason(path: Path, number: int, line: str) -> str:
    """The reason of the marker ``line`` (line ``number`` of ``path``); DocsError if it has none."""
    body = _MARKER_BODY.match(_MARKER.match(line).group("body"))
    if body is None or body.group("verb") != "skip":
        raise DocsError(f"{path}:{number}: unknown docs-test marker {line.strip()!r} (use 'docs-test: skip — reason')")
    if not body.group("reason"):
        raise DocsError(f"{path}:{number}: docs-test marker without a reason: {line.strip()!r}")
    return body.group("reason")


def _check_text_block(block: Block) -> None:
    """DocsError if a ``text`` block holds a line that reads as a command (it belongs in a command block)."""
    for offset, line in enumerate(block.code.splitlines(), start=1):
        if _COMMAND_LINE.match(line):
            raise DocsError(f"{block.path}:{block.line + offset}: a command in a text block "
                            f"(use a bash block): {line.strip()!r}")


def read_blocks(path: Path) -> list[Block]:
    """Every fenced block of the Markdown file ``path``, in order.

    Raises
    ------
    DocsError
        A fence without a language or with an unknown one, an unclosed fence, a marker without a
        reason or not followed by a fence, or a command line in a ``text`` block.
    """
    lines = path.read_text(encoding="utf-8").splitlines()
    blocks: list[Block] = []
    pending: tuple[int, str] | None = None  # (line, reason) of a marker waiting for its fence
    number = 0
    while number < len(lines):
        line = lines[number]
        number += 1
        if _MARKER.match(line):
            pending = (number, _marker_reason(path, number, line))
            continue
        fence = _FENCE.match(line)
        if fence is None:
            if line.strip() and pending is not None:
                raise DocsError(f"{path}:{pending[0]}: docs-test marker not followed by a fenced block")
            continue
        start, language = number, fence.group(2)
        if language not in COMMAND_LANGUAGES | PYTHON_LANGUAGES | DATA_LANGUAGES:
            raise DocsError(f"{path}:{start}: fence language {language!r} is none of "
                            f"{sorted(COMMAND_LANGUAGES | PYTHON_LANGUAGES | DATA_LANGUAGES)}"
                            + (" (name one: text for trees and output)" if not language else ""))
        body: list[str] = []
        while number < len(lines) and not lines[number].lstrip().startswith(fence.group(1)):
            body.append(lines[number])
            number += 1
        if number == len(lines):
            raise DocsError(f"{path}:{start}: fence not closed")
        number += 1
        block = Block(path, start, language, "\n".join(body) + "\n", pending[1] if pending else None)
        if block.skip is not None and not block.runnable:
            raise DocsError(f"{path}:{pending[0]}: docs-test marker on a {language} block, which is not run")
        if language == "text":
            _check_text_block(block)
        blocks.append(block)
        pending = None
    if pending is not None:
        raise DocsError(f"{path}:{pending[0]}: docs-test marker not followed by a fenced block")
    return blocks


def shadow_tree(folder: Path, root: Path = ROOT) -> Path:
    """Link every entry of ``root`` but :data:`OUTPUT_FOLDERS` and :data:`NOT_LINKED` into ``folder``; returns
    ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    for entry in root.iterdir():
        if entry.name not in OUTPUT_FOLDERS | NOT_LINKED and not (folder / entry.name).exists():
            (folder / entry.name).symlink_to(entry)
    return folder


def block_environment() -> dict[str, str]:
    """The environment of a block: this one, the interpreter's ``bin/`` first on ``PATH``, no
    Debian installs by ``./run`` (PUS6_NO_APT=1) and matplotlib without a display."""
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    env.update(PUS6_NO_APT="1", MPLBACKEND="Agg")
    return env


def _console_commands(code: str) -> str:
    """The commands of a ``console`` block: its ``$ `` lines without the prompt."""
    return "".join(line[2:] + "\n" for line in code.splitlines() if line.startswith("$ "))


def run_block(block: Block, folder: Path, timeout: float = BLOCK_TIMEOUT) -> subprocess.CompletedProcess:
    """Run ``block`` in ``folder`` (see the module docstring); the finished process, output captured.

    Raises
    ------
    ValueError
        ``block`` is not a command or Python block.
    """
    if block.language in PYTHON_LANGUAGES:
        script = folder / f"docs_block_{block.line}.py"
        script.write_text(block.code, encoding="utf-8")
        command = [sys.executable, script.name]
    elif block.language in COMMAND_LANGUAGES:
        code = _console_commands(block.code) if block.language == "console" else block.code
        command = ["bash", "-e", "-c", code, block.where()]
    else:
        raise ValueError(f"{block.where()}: a {block.language} block is not run")
    # A session of its own: on a time-out the whole process group goes (servers, dask workers).
    with subprocess.Popen(command, cwd=folder, env=block_environment(), stdout=subprocess.PIPE,
                          stderr=subprocess.PIPE, stdin=subprocess.DEVNULL, text=True, start_new_session=True) as process:
        try:
            stdout, stderr = process.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            stdout, stderr = process.communicate()
            stderr += f"\n[docs test] killed after {timeout} s"
        return subprocess.CompletedProcess(command, process.returncode, stdout, stderr)


def markdown_files(root: Path = ROOT) -> list[Path]:
    """README.md and docs/*.md of ``root``."""
    return [root / "README.md", *sorted((root / "docs").glob("*.md"))]
