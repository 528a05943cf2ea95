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

from .errors import CosimError


class RunDirError(CosimError):
    """The parent of the run directories cannot be made or written."""


def check_writable(out: Path) -> Path:
    """Make `out` if needed and prove it writable (a file made and removed in it).

    :raises RunDirError: it cannot be made (a file in the way, no permission) or written
    """
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / f".write-test-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise RunDirError(
            f"cannot write run directories under {out}: {exc.strerror or exc}"
        ) from None
    return out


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
    out = check_writable(Path(out))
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
