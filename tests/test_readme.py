"""The README's examples: the library example runs and is consistent; commands do not share folders."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

README = (Path(__file__).resolve().parent.parent / "README.md").read_text()


def _blocks(language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", README, flags=re.DOTALL)


def test_the_library_example_passes_the_wrench_to_both_dynamics_calls():
    (code,) = [block for block in _blocks("python") if "forward_dynamics" in block]
    assert re.search(r"inverse_dynamics\(.*wrench=wrench", code) and re.search(r"forward_dynamics\(.*wrench=wrench", code)
    namespace: dict = {}
    exec(compile(code, "README.md", "exec"), namespace)
    # The forces that hold the pose against the wrench leave it at rest under the same wrench.
    np.testing.assert_allclose(namespace["x_ddot"], 0.0, atol=1e-9)


def test_no_two_commands_of_the_readme_write_to_the_same_folder():
    outs = [match for block in _blocks("bash") for match in re.findall(r"--out (\S+)", block)]
    assert len(outs) >= 3
    assert len(outs) == len(set(outs)), outs
