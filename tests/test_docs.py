"""Docs that run as written: every command and Python block of README.md and docs/*.md is run.

Each Markdown file's blocks run in order, as a reader follows the page, in one temporary folder
that links to the repository's files (``tests/docs_blocks.py``): a later block may use what an
earlier one wrote (``results/paper-case1``), and nothing is written into the repository. A block
marked ``<!-- docs-test: skip — reason -->`` is not run; the closing lines of a pytest run that
includes this file give the count run and the count marked, with the reasons
(``tests/conftest.py``).
"""

from __future__ import annotations

import os
import re
import shutil
from pathlib import Path

import pytest
from docs_blocks import ROOT, Block, DocsError, markdown_files, read_blocks, run_block, shadow_tree

#: Blocks left to work in progress elsewhere, as (file, text in the block) -> reason: counted as
#: marked, like a skip marker in the Markdown. Listed only while the block fails.
PENDING: dict[tuple[str, str], str] = {}
#: Pages whose commands use the native FMUs of ``./run fmu`` in ``build/fmu-native``.
NATIVE_FMU_PAGES = frozenset({"docs/fmu.md", "docs/sweeps.md"})
#: A block that runs fmusim (the FMI standard's reference simulator), a command on a user's ``PATH``.
_FMUSIM = re.compile(r"^\s*fmusim\s", re.MULTILINE)


def pending_reason(block: Block) -> str | None:
    """The reason of ``block``'s :data:`PENDING` entry, or None."""
    where = block.path.relative_to(ROOT).as_posix() if block.path.is_relative_to(ROOT) else block.path.name
    return next((reason for (path, text), reason in PENDING.items() if path == where and text in block.code), None)


def collect(root: Path = ROOT) -> tuple[list[Block], list[Block]]:
    """The runnable blocks of ``root``'s Markdown files: (to run, marked), each in file order."""
    run, marked = [], []
    for path in markdown_files(root):
        for block in read_blocks(path):
            if block.runnable:
                (marked if block.skip or pending_reason(block) else run).append(block)
    return run, marked


def summary(root: Path = ROOT) -> list[str]:
    """Lines for the end of a test run: the counts of blocks run and marked, and each mark's reason."""
    run, marked = collect(root)
    lines = [f"docs blocks: {len(run)} run, {len(marked)} marked (tests/test_docs.py)"]
    lines += [f"  marked {block.where()}: {block.skip or pending_reason(block)}" for block in marked]
    return lines


def run_page(blocks: list[Block], folder: Path) -> list[str]:
    """Run the unmarked runnable ``blocks`` of one page in order in ``folder``; a message per failure."""
    shadow_tree(folder)
    failures = []
    for block in blocks:
        if not block.runnable or block.skip or pending_reason(block):
            continue
        done = run_block(block, folder)
        if done.returncode != 0:
            failures.append(f"{block.where()} ({block.language}) exited {done.returncode}:\n{block.code}"
                            f"--- stdout (end)\n{done.stdout[-3000:]}\n--- stderr (end)\n{done.stderr[-3000:]}")
    return failures


def provide_native_fmus(folder: Path, fmu_dir: Path) -> Path:
    """``folder/build/fmu-native`` as ``./run fmu`` leaves it (``build_fmu.py --kind native``): the
    FMUs and SSP built once for the test session (``fmu_dir``) and the plant's fmusim inputs."""
    import build_fmu

    target = shutil.copytree(fmu_dir, folder / "build" / "fmu-native")
    build_fmu.write_plant_inputs(target, target / "Pus6Plant.fmu")
    return target


def fmusim_folder() -> Path | None:
    """The folder holding fmusim (``../shared/tools/fmi-hosts`` of the repository), or None when absent."""
    from native_tools import FMI_HOSTS  # fmpy: imported by native_tools

    return FMI_HOSTS if (FMI_HOSTS / "fmusim").is_file() else None


@pytest.mark.parametrize("page", markdown_files(), ids=lambda path: path.relative_to(ROOT).as_posix())
def test_every_block_of_the_page_runs_as_written(page, tmp_path, request, monkeypatch):
    """The page's blocks in order; pages using ``build/fmu-native`` get the session's native FMUs
    there, fmusim's folder goes first on ``PATH``, and without it the fmusim blocks are skipped."""
    name = page.relative_to(ROOT).as_posix()
    blocks = read_blocks(page)
    if name in NATIVE_FMU_PAGES:
        provide_native_fmus(tmp_path / "work", request.getfixturevalue("native_fmu_dir"))
    hosts = fmusim_folder()
    if hosts is not None:
        monkeypatch.setenv("PATH", f"{hosts}{os.pathsep}{os.environ.get('PATH', '')}")
    fmusim_blocks = [block for block in blocks if block.runnable and _FMUSIM.search(block.code)]
    failures = run_page([block for block in blocks if hosts is not None or block not in fmusim_blocks],
                        tmp_path / "work")
    assert not failures, "\n\n".join(failures)
    if fmusim_blocks and hosts is None:
        pytest.skip(f"{name}: the other blocks ran; its fmusim blocks need ../shared/tools/fmi-hosts/fmusim")


def test_the_sweep_page_shows_the_shipped_example_sweep_file():
    """The sweep file of docs/sweeps.md is studies/sweeps/eps-vs-step.toml (after its header comments),
    so the page's commands run the file it shows."""
    shown = next(block for block in read_blocks(ROOT / "docs" / "sweeps.md") if block.language == "toml")
    lines = (ROOT / "studies" / "sweeps" / "eps-vs-step.toml").read_text(encoding="utf-8").splitlines(keepends=True)
    body = "".join(lines[next(n for n, line in enumerate(lines) if not line.startswith("#")):])
    assert shown.code == body


def test_the_sweep_page_names_the_figures_a_sweep_writes(tmp_path):
    from pus6.sweeps.plots import save_summary_figures
    from pus6.sweeps.spec import load_sweep

    spec = load_sweep(ROOT / "studies" / "sweeps" / "eps-vs-step.toml")
    rows = [{"model_error.eps_M": eps, "simulation.step": step, "point": n, "status": "ok", "max_abs_force_N": 60.0 + n}
            for n, (eps, step) in enumerate([(0.0, 0.001), (0.0, 0.002), (0.1, 0.001), (0.1, 0.002)])]
    written = [path.name for path in save_summary_figures(rows, spec, tmp_path)]
    page = (ROOT / "docs" / "sweeps.md").read_text(encoding="utf-8")
    assert len(written) == 3 and [name for name in written if f"`{name}`" not in page] == []


def test_the_markdown_files_hold_only_well_formed_blocks_and_some_run():
    run, marked = collect()
    for line in summary():
        print(line)
    assert len(run) >= 10 and all(block.skip or pending_reason(block) for block in marked)


def test_python_blocks_use_public_api_only():
    private = re.compile(r"^\s*(from\s+\S*\._\w+|import\s+\S*\._\w+|from\s+\S+\s+import\s+.*\b_\w+)", re.MULTILINE)
    offenders = [block.where() for path in markdown_files() for block in read_blocks(path)
                 if block.language == "python" and private.search(block.code)]
    assert not offenders, f"Python blocks importing private names: {offenders}"


# ---------------------------------------------------------------------------- the collector itself
SYNTHETIC = """# A page

```bash
echo ok > written.txt
```

<!-- docs-test: skip — waits for a browser -->
```bash
sleep 1000
```

```python
from pathlib import Path
assert Path("written.txt").read_text() == "ok\\n"
```

```bash
false
touch never
```

```toml
key = 1
```
"""


def test_the_collector_runs_blocks_in_order_skips_marked_ones_and_reports_a_failing_one(tmp_path):
    page = tmp_path / "page.md"
    page.write_text(SYNTHETIC)
    blocks = read_blocks(page)
    assert [(b.language, b.skip) for b in blocks] == [("bash", None), ("bash", "waits for a browser"),
                                                      ("python", None), ("bash", None), ("toml", None)]
    (failure,) = run_page(blocks, tmp_path / "work")  # the python block sees what the first wrote; bash -e stops
    assert failure.startswith(f"{page}:17 (bash) exited 1") and "touch never" in failure
    assert not (tmp_path / "work" / "never").exists()


@pytest.mark.parametrize("text, message", [
    ("<!-- docs-test: skip -->\n```bash\nsleep 1000\n```\n", "marker without a reason"),
    ("<!-- docs-test: skip — -->\n```bash\nsleep 1000\n```\n", "marker without a reason"),
    ("<!-- docs-test: run-later — why -->\n```bash\ntrue\n```\n", "unknown docs-test marker"),
    ("<!-- docs-test: skip — why -->\nText.\n```bash\ntrue\n```\n", "not followed by a fenced block"),
    ("<!-- docs-test: skip — why -->\n```toml\nkey = 1\n```\n", "on a toml block, which is not run"),
    ("```\nls\n```\n", "fence language ''"),
    ("```rust\nfn main() {}\n```\n", "fence language 'rust'"),
    ("```bash\ntrue\n", "fence not closed"),
    ("```text\n.venv/bin/pus6 run paper-case1\n```\n", "a command in a text block"),
])
def test_the_collector_refuses_bad_markers_and_fences(tmp_path, text, message):
    page = tmp_path / "page.md"
    page.write_text(text)
    with pytest.raises(DocsError, match=re.escape(message)):
        read_blocks(page)


def test_a_text_block_may_hold_a_synopsis_and_output(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("```text\npus6 workspace [--points N]\npus6 FMU (plant): cannot start\n```\n")
    assert [block.language for block in read_blocks(page)] == ["text"]
