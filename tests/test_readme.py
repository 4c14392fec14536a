"""The README's quick start runs as written."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_quick_start_runs(capsys):
    block = re.search(r"```python\n(.*?)```", README.read_text(), re.S)
    assert block is not None, "README has no Python quick start"
    exec(compile(block.group(1), "README.md", "exec"), {})
    lines = capsys.readouterr().out.strip().splitlines()
    test_mffe = eval(lines[-1], {})  # the printed {sensor: MFFE} mapping
    assert set(test_mffe) == {"sprung_acc", "spring_defl"}
    # The road reconstruction is accurate: a few percent at most on both sensors.
    assert max(test_mffe.values()) < 5.0
