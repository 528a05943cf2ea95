"""What a planner that declares a risk believes it keeps clear, rebuilt from its PlanRequests
with its own code: the planner side of the co-simulator's chance-constraint audit
(`cosim.chance_audit`), so that the core knows no planner by name.

A belief (`chance_belief(name, options)`; None for a planner that declares no risk) has
`declared` (its risk) and two methods:

- `beliefs(request, taus, max_range, match)`: per predicted road user within `max_range` of
  the ego, (road user id or None, is a VRU, [(tau, mu, sigma)]) at the prediction times `taus`
  within its horizon; `match(t, x, y, vru, known_id)` names the road user the co-simulator sees
  nearest to a position reported at t (or `known_id` itself, if it is one);
- `outside(err, normal, sigma)`: which realised-minus-predicted errors (n, 2) [m] lie outside the
  region kept clear, with the unit normals towards the ego (n, 2) and the covariances (n, 3:
  s_xx, s_xy, s_yy) [m^2] of the predictions.

The beliefs themselves are in the planners' packages: `planners.ca_mpc.belief` (ca-mpc,
t-mpc: D4.2 eq. 2.7) and `planners.mpcc_belief` (eq. 5.11).
"""

from __future__ import annotations

import dataclasses
from typing import Any, Mapping


def settings_from(cls, options: Mapping[str, Any] | None):
    """`cls` (a settings dataclass) with the options that name its fields."""
    names = {f.name for f in dataclasses.fields(cls)}
    return cls(**{k: v for k, v in (options or {}).items() if k in names})


def chance_belief(name: str, options: Mapping[str, Any] | None = None):
    """The belief of planner `name` with `options`, or None if it declares no risk."""
    if name in ("ca-mpc", "t-mpc"):
        from .ca_mpc.belief import CaMpcBelief

        return CaMpcBelief(dict(options or {}))
    if name == "mpcc":
        from .mpcc_belief import MpccBelief

        return MpccBelief(dict(options or {}))
    return None
