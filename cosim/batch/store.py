"""The batch directory: what a batch is (`batch.json`), one result file per finished variant
(`rows/v00003.json`, written atomically as each variant finishes) and the tables.

Because every finished variant is on disk at once, Ctrl-C or a killed batch loses only the
variants that were running, and `--resume` runs exactly the variants without a result file.
A batch directory belongs to one batch definition (scenario, its variant space and files, seed,
duration, planner settings); resuming it with another definition is refused, naming the field.
The number of variants is not part of the definition: a resumed batch may grow.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path

from ..scenario import Scenario
from .errors import BatchError

FORMAT = 1


def scenario_digest(scenario: Scenario) -> str:
    """SHA-256 over the scenario's SUMO and settings files: a resumed batch runs the same world."""
    h = hashlib.sha256()
    files = [
        scenario.folder / "scenario.toml",
        scenario.net_file,
        *scenario.route_files,
        *scenario.additional_files,
    ]
    for p in files:
        if p.is_file():
            h.update(p.name.encode())
            h.update(p.read_bytes())
    return h.hexdigest()[:16]


def _clean(obj):
    """JSON with NaN as null."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    return obj


@dataclass
class BatchDir:
    """A batch's directory."""

    path: Path

    @property
    def rows_dir(self) -> Path:
        return self.path / "rows"

    @property
    def spec_file(self) -> Path:
        return self.path / "batch.json"

    def open(self, definition: dict, resume: bool) -> None:
        """Create the directory, or check that it holds this batch (with `resume`)."""
        if self.spec_file.is_file():
            if not resume:
                raise BatchError(
                    f"batch directory '{self.path}' already holds a batch; pass "
                    f"--resume to complete it or choose another --out"
                )
            old = json.loads(self.spec_file.read_text(encoding="utf-8"))
            for key in sorted(set(old.get("definition", {})) | set(definition)):
                if old.get("definition", {}).get(key) != _clean(definition).get(key):
                    raise BatchError(
                        f"cannot resume '{self.path}': its batch has another "
                        f"{key} ({old['definition'].get(key)!r}, now "
                        f"{_clean(definition).get(key)!r})"
                    )
        elif self.path.exists() and any(self.path.iterdir()) and not resume:
            raise BatchError(f"--out '{self.path}' exists and is not empty; choose another --out")
        self.rows_dir.mkdir(parents=True, exist_ok=True)
        tmp = self.spec_file.with_suffix(".tmp")
        tmp.write_text(
            json.dumps({"format": FORMAT, "definition": _clean(definition)}, indent=2) + "\n",
            encoding="utf-8",
        )
        tmp.replace(self.spec_file)

    def finished(self) -> dict[int, dict]:
        """The result rows on disk, by variant index."""
        out = {}
        if not self.rows_dir.is_dir():
            return out
        for p in sorted(self.rows_dir.glob("v*.json")):
            row = json.loads(p.read_text(encoding="utf-8"))
            out[int(row["variant"])] = row
        return out

    def write_row(self, row: dict) -> None:
        path = self.rows_dir / f"v{int(row['variant']):05d}.json"
        tmp = path.with_suffix(".tmp")
        tmp.write_text(json.dumps(_clean(row), sort_keys=True) + "\n", encoding="utf-8")
        tmp.replace(path)


def flat_row(row: dict) -> dict:
    """A stored row as table columns: params and metrics spread out."""
    out = {k: v for k, v in row.items() if k not in ("params", "metrics")}
    out.update(row.get("params") or {})
    out.update(row.get("metrics") or {})
    return out
