"""CasADi `nlpsol` option dicts shared by the optimisation-based planners (`mpcc`, `ca_mpc`,
`trajgen.mpc`, `trajgen.bezier_opt`): one definition of the quiet set-up of each solver (no
banner, no iteration log, no timing table; a failed QP or NLP step reported in the solver's
stats instead of raised) and of the option names the planners set on top.

Every builder returns a new dict that the caller may extend; the planners' own numbers
(iteration caps, tolerances, warm-start pushes) are arguments, never defaults hidden here, except
where every user gives the same value.
"""

from __future__ import annotations

from typing import Any, Iterable, Sequence

IPOPT_WARM_START: dict[str, Any] = {
    "warm_start_init_point": "yes",
    "warm_start_bound_push": 1e-6,
    "warm_start_mult_bound_push": 1e-6,
}
"""ipopt options that start from the given primal and dual guess (pass as **IPOPT_WARM_START)."""
QRQP_QUIET: dict[str, Any] = {"print_iter": False, "print_header": False}
"""qrqp's (sqpmethod's dense QP solver) printing switched off."""


def ipopt(
    max_iter: int, tol: float, acceptable_tol: float, acceptable_iter: int, **more: Any
) -> dict[str, Any]:
    """Quiet ipopt (`print_level` 0, no banner) with these limits; `more`: further ipopt
    options (`mu_init`, `linear_solver`, `**IPOPT_WARM_START`, ...)."""
    return {
        "print_time": False,
        "ipopt": {
            "print_level": 0,
            "sb": "yes",
            "max_iter": max_iter,
            "tol": tol,
            "acceptable_tol": acceptable_tol,
            "acceptable_iter": acceptable_iter,
            **more,
        },
    }


def fatrop(
    max_iter: int, equality: Sequence[bool], mu_init: float = 1e-2, tol: float = 1e-4, **more: Any
) -> dict[str, Any]:
    """Quiet fatrop with its OCP structure detected from the NLP (`equality`: which rows of g
    are equalities); `more`: further `nlpsol` options (not fatrop's own)."""
    return {
        "print_time": False,
        "structure_detection": "auto",
        "equality": equality,
        "fatrop": {"print_level": 0, "max_iter": max_iter, "mu_init": mu_init, "tol": tol},
        **more,
    }


def sqpmethod(
    qpsol: str, qpsol_options: dict[str, Any], max_iter: int, **more: Any
) -> dict[str, Any]:
    """Quiet CasADi SQP over QP solver `qpsol` (its options `qpsol_options`), at most `max_iter`
    iterations, failures in the stats rather than raised (also the QP's); `more`: further
    sqpmethod options (`tol_pr`, `tol_du`, `max_iter_ls`, ...)."""
    return {
        "print_time": False,
        "print_header": False,
        "print_iteration": False,
        "print_status": False,
        "error_on_fail": False,
        "max_iter": max_iter,
        "qpsol": qpsol,
        "qpsol_options": {"error_on_fail": False, **qpsol_options},
        **more,
    }


def jit(flags: Iterable[str]) -> dict[str, Any]:
    """Compile the NLP's functions with the machine's C compiler (`compiler` "shell") and these
    compiler flags, quietly."""
    return {
        "jit": True,
        "compiler": "shell",
        "jit_options": {"flags": list(flags), "verbose": False},
    }
