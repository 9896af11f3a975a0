"""The plugin seam of the pus6 command line and the simulation observer (no viewer involved).

* every recorded sample reaches the ``observer`` of :func:`pus6.sim.simulation.simulate`;
* ``pus6.cli`` loads ``pus6.cli`` entry points: a plugin adds a subcommand, an option and an
  observer of ``pus6 run``; a broken plugin is reported and skipped;
* imports point one way: no module of pus6 imports the viewer.
"""

from __future__ import annotations

import ast
import importlib.metadata
from pathlib import Path

import numpy as np

import pus6
from pus6 import cli
from pus6.scenario import load_scenario


def test_observer_sees_every_recorded_sample():
    seen = []
    result = load_scenario("paper-case1").run(duration=0.02, observer=lambda t, v: seen.append((t, v["x"].copy())))
    assert [t for t, _ in seen] == result.time.tolist()
    np.testing.assert_array_equal(np.array([x for _, x in seen]), result.signals["x"])


class _EntryPoint:
    """Stands in for an installed entry point."""

    def __init__(self, name: str, register) -> None:
        self.name, self.value, self._register = name, f"tests:{name}", register

    def load(self):
        return self._register


def test_plugins_add_commands_options_and_run_observers(monkeypatch, tmp_path, capsys):
    events = []

    class Observer:
        def sample(self, t, values):
            events.append(("sample", t))

        def finish(self, result, folder):
            events.append(("finish", folder))

    def register(extension):
        hello = extension.commands.add_parser("hello", help="say hello")
        hello.set_defaults(handler=lambda args: print("hello from a plugin") or 0)
        extension.run_parser.add_argument("--watch", action="store_true")
        extension.add_run_observer(lambda args, scenario: Observer() if args.watch else None)

    def broken(extension):
        raise RuntimeError("cannot register")

    plugins = [_EntryPoint("demo", register), _EntryPoint("broken", broken)]
    monkeypatch.setattr(pus6.cli.plugins, "entry_points", lambda group: plugins if group == "pus6.cli" else [])
    assert cli.main(["hello"]) == 0
    captured = capsys.readouterr()
    assert "hello from a plugin" in captured.out
    assert "command plugin 'broken' (tests:broken) was skipped: RuntimeError: cannot register" in captured.err

    out = tmp_path / "run"
    assert cli.main(["run", "paper-case1", "--duration", "0.005", "--out", str(out), "--no-plots", "--quiet"]) == 0
    assert events == []
    assert (
        cli.main(
            ["run", "paper-case1", "--duration", "0.005", "--out", str(out), "--overwrite", "--no-plots", "--quiet",
             "--watch"]
        )
        == 0
    )
    assert [kind for kind, _ in events] == ["sample"] * 6 + ["finish"]
    assert events[-1] == ("finish", out)


def test_the_viewer_is_declared_as_a_plugin():
    names = {ep.name: ep.value for ep in importlib.metadata.entry_points(group="pus6.cli")}
    assert names.get("viewer") == "viewer.cli:register"


def test_pus6_never_imports_the_viewer():
    package = Path(pus6.__file__).parent
    offenders = []
    for path in package.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                modules = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                modules = [node.module or ""]
            else:
                continue
            offenders += [f"{path.name}: {m}" for m in modules if m == "viewer" or m.startswith("viewer.")]
    assert offenders == []
