"""Run directories: written completely or not at all.

Everything goes into a hidden `.partial` directory next to the final one; only a finished run
is renamed to `runs/<scenario>-<timestamp>/`. A failed run leaves nothing behind.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from contextlib import contextmanager
from pathlib import Path


def _final_name(out: Path, scenario: str) -> Path:
    stamp = time.strftime("%Y%m%d-%H%M%S")
    path = out / f"{scenario}-{stamp}"
    n = 1
    while path.exists():
        n += 1
        path = out / f"{scenario}-{stamp}-{n}"
    return path


@contextmanager
def run_directory(out: Path, scenario: str):
    """Yield a scratch directory; on success it becomes the run directory, whose final path is
    then available as `holder[0]` (the yielded value is a list [scratch, final])."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    final = _final_name(out, scenario)
    scratch = out / f".{final.name}.partial"
    scratch.mkdir()
    holder = [scratch, final]
    try:
        yield holder
    except BaseException:
        shutil.rmtree(scratch, ignore_errors=True)
        raise
    os.replace(scratch, final)
    holder[0] = final


def write_json(path: Path, data) -> None:
    path.write_text(
        json.dumps(data, indent=2, sort_keys=False, allow_nan=False) + "\n", encoding="utf-8"
    )
