"""The EXP1 planners' options (registry `options`, scenario.toml `planner_options`,
`--option KEY=VALUE`), typed by `planners.options`, onto their settings dataclasses.
`weights_file` loads a weights file first; weight options given beside it override its values.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Mapping

from ..errors import PlannerOptionError
from ..options import settings_instances
from .settings import CaMpcSettings, CaMpcWeights, WeightsFileError, load_weights


@dataclass(frozen=True)
class FileOptions:
    weights_file: str = ""
    """Weights file (TOML, `[weights]` table) to start from; "" = Table 1's values."""


def ca_mpc_settings(
    options: Mapping[str, Any], planner: str = "ca-mpc"
) -> tuple[CaMpcSettings, CaMpcWeights, dict[str, Any]]:
    """(settings, weights, options left over) from typed options (`planners.options`); the
    weights start from `weights_file` when one is given. PlannerOptionError for a value a
    settings class refuses or a weights file that cannot be read."""
    (settings, files, weights), left = settings_instances(
        planner, options, CaMpcSettings, FileOptions, CaMpcWeights
    )
    if files.weights_file:
        try:
            base = load_weights(files.weights_file)
        except WeightsFileError as exc:
            raise PlannerOptionError(f"planner '{planner}': option 'weights_file': {exc}") from None
        given = {k: options[k] for k in options if k in {f.name for f in dataclasses.fields(base)}}
        weights = dataclasses.replace(base, **given)
    return settings, weights, left
