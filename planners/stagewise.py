"""Derivatives of a stage-ordered NLP from one stage function, compiled to C once.

Shared by EXP1's local planner (`planners.ca_mpc.problem`) and EXP8's MPCC (`planners.mpcc`).
CasADi's own `nlp_hess_l` / `nlp_jac_fg` of a stage-ordered NLP is one straight-line SX function
of the whole horizon (EXP1: 170 k instructions; its C code, 15 MB, takes gcc minutes and
gigabytes), and the SX virtual machine spends a large share of a solve in it. The NLP is a sum
over stages,

    f = sum_k l_k(x_k, u_k) + l_N(x_N),
    g = (x_1 - F_0(x_0, u_0), x_2 - F_1(x_1, u_1), h_1(x_1, u_1), ..., h_N(x_N)),

so the Jacobian of g is block banded and the Hessian of the Lagrangian

    L = sum_k [ lam_f l_k(x_k, u_k) - lam_dyn,k' F(x_k, u_k) + lam_path,k' h_k(x_k, u_k) ]
        + lam_f l_N(x_N) + lam_N' h_N(x_N)      (+ terms linear in x_{k+1})

is block diagonal, one block per stage: the derivatives of one stage function (the same
expressions the NLP inlines) evaluated for every stage with its own variables, parameter
columns and multipliers, and the terminal block. One stage is small (EXP1: 1/35 of the code),
so it compiles in seconds; `StageDerivatives` maps it over the horizon and places the blocks.
Stage 0 has no path rows in the NLP: its path multipliers are zero. With a least-squares cost
(`hessian="gauss-newton"`) the stage function also returns its residuals r_k, and the Hessian
block is the Gauss-Newton one, 2 lam_f J_r' J_r (the constraints' curvature left out).

Compiled code is cached on disk (`cache_dir()`), keyed by a hash of the generated C source and
the compiler command, so only the first build on a machine pays the compiler. Without a C
compiler (or when compiling fails) the same functions run in CasADi's virtual machine: the
same numbers up to rounding, only slower.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from contextlib import contextmanager
from pathlib import Path

import casadi as ca

CFLAGS = ("-O2", "-ffp-contract=off", "-fPIC", "-shared")
"""Compiler flags of the stage functions. `-ffp-contract=off`: no fused multiply-adds, so the
compiled values are CasADi's virtual machine's bit for bit on every architecture (x86-64's
baseline has no FMA; on aarch64 gcc would fuse by default and move the last bits)."""


def cache_dir() -> Path:
    """Where compiled stage functions are kept: $COSIM_CACHE_DIR, else $XDG_CACHE_HOME/cosim,
    else ~/.cache/cosim (a `casadi` folder in it)."""
    root = os.environ.get("COSIM_CACHE_DIR")
    if root:
        return Path(root) / "casadi"
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "cosim" / "casadi"


def compiler() -> str | None:
    """The C compiler to use ($CC, else cc / gcc / clang on the PATH), None if there is none."""
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return name
    return None


def compiled(f: ca.Function, reverse: bool = False) -> tuple[ca.Function, bool]:
    """`f` as a function loaded from compiled C (built or taken from the cache), and whether
    it is; `f` itself when there is no compiler or the build fails. `reverse`: the library
    also holds f's reverse derivative (`adj1_<name>`, found by `casadi.external`), for a
    function CasADi must differentiate (an NLP's objective and constraints)."""
    cc = compiler()
    if cc is None:
        return f, False
    name = f.name()
    with tempfile.TemporaryDirectory(prefix="cosim-cg-") as tmp:
        src = Path(tmp) / f"{name}.c"
        gen = ca.CodeGenerator(src.name, {"with_header": False})
        gen.add(f)
        if reverse:
            gen.add(f.reverse(1))
        gen.generate(tmp + os.sep)
        code = src.read_bytes()
        key = hashlib.sha256(
            code + " ".join((cc,) + CFLAGS).encode() + ca.__version__.encode()
        ).hexdigest()[:20]
        lib = cache_dir() / f"{name}_{key}.so"
        try:
            lib.parent.mkdir(parents=True, exist_ok=True)
            with _locked(lib.with_name(lib.name + ".lock")):  # T-MPC's workers: one compiles
                if not lib.is_file():
                    out = Path(tmp) / "out.so"
                    subprocess.run(
                        [cc, *CFLAGS, str(src), "-o", str(out), "-lm"],
                        check=True,
                        capture_output=True,
                        timeout=600,
                    )
                    part = lib.with_name(lib.name + f".{os.getpid()}.part")
                    shutil.copyfile(out, part)
                    os.replace(part, lib)  # atomic: nobody loads half a library
        except (OSError, subprocess.SubprocessError):
            return f, False
    try:
        return ca.external(name, str(lib)), True
    except RuntimeError:
        return f, False


@contextmanager
def _locked(path: Path):
    """An exclusive lock on `path` (POSIX; elsewhere none)."""
    try:
        import fcntl
    except ImportError:  # not POSIX: at worst two processes compile the same file
        yield
        return
    with open(path, "a") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


class StageDerivatives:
    """sqpmethod's `hess_lag` (x, p, lam_f, lam_g) -> Hessian of the Lagrangian (block
    diagonal), `jac_fg` (x, p) -> (f, grad f, g, jac g) and the NLP `fg` (x, p) -> (f, g),
    assembled from `stage` and `terminal` over the horizon; compiled when possible (all
    three, or none: `compiled`).

    - `stage(x_k, u_k, *q_k) -> (cost_k, F(x_k, u_k), rows_k[, res_k])`: stage k's cost, next
      state and path rows (stage 0's rows are not in the NLP), with `hessian="gauss-newton"`
      also the residuals whose squares are the cost's curvature;
    - `terminal(x_N, *q_N) -> (cost_N, rows_N[, res_N])` (rows_N may be empty);
    - `layout.stage_params(P) -> (q^1, q^2, ...)`: the parameter vector P (`layout.np`) as
      the stage functions' parameter arguments, each a column every stage shares or one
      column per stage k = 0..N (the last one the terminal's); N is `layout.stages` (or, for
      EXP1's layout, `layout.cfg.horizon_steps`).

    Variables are stage-ordered, w = (x_0, u_0, ..., x_{N-1}, u_{N-1}, x_N), and the rows
    g = (x_1 - F_0, x_2 - F_1, rows_1, ..., x_N - F_{N-1}, rows_{N-1}, rows_N). The functions
    are named after the stage function (`<prefix>_stage` -> `<prefix>_hess_lag`, ...)."""

    def __init__(
        self,
        stage: ca.Function,
        terminal: ca.Function,
        layout,
        compile: bool = True,
        hessian: str = "exact",
    ) -> None:
        if hessian not in ("exact", "gauss-newton"):
            raise ValueError(f"hessian must be 'exact' or 'gauss-newton', not {hessian!r}")
        gn = hessian == "gauss-newton"
        n = getattr(layout, "stages", None) or layout.cfg.horizon_steps
        prefix = stage.name().removesuffix("_stage")
        nx, nu = stage.size1_in(0), stage.size1_in(1)
        nz = nx + nu
        x, u = ca.SX.sym("x", nx), ca.SX.sym("u", nu)
        qs = [ca.SX.sym(f"q{i}", stage.sparsity_in(i)) for i in range(2, stage.n_in())]
        nr = stage.size1_out(2)
        lam_f, lam_dyn, lam_rows = (
            ca.SX.sym("lam_f"),
            ca.SX.sym("lam_dyn", nx),
            ca.SX.sym("lam_rows", nr),
        )
        cost, nxt, rows, *res = stage(x, u, *qs)
        z = ca.vertcat(x, u)
        if gn:
            jr = ca.jacobian(res[0], z)
            hess_in, hess_out = [x, u, *qs, lam_f], 2.0 * lam_f * ca.mtimes(jr.T, jr)
        else:
            lag = lam_f * cost - ca.dot(lam_dyn, nxt) + ca.dot(lam_rows, rows)
            hess_in, hess_out = [x, u, *qs, lam_f, lam_dyn, lam_rows], ca.hessian(lag, z)[0]
        fns = {
            "hess": ca.Function(f"{prefix}_stage_hess", hess_in, [hess_out]),
            "jac": ca.Function(
                f"{prefix}_stage_jac",
                [x, u, *qs],
                [cost, ca.gradient(cost, z), nxt, ca.jacobian(nxt, z), rows, ca.jacobian(rows, z)],
            ),
        }
        xn = ca.SX.sym("xN", nx)
        nt = terminal.size1_out(1)  # the terminal stage's path rows (0: none)
        lam_t = ca.SX.sym("lam_t", nt)
        qt = [ca.SX.sym(f"q{i}", terminal.sparsity_in(i)) for i in range(1, terminal.n_in())]
        term, term_rows, *term_res = terminal(xn, *qt)
        if gn:
            jt = ca.jacobian(term_res[0], xn)
            term_hess = 2.0 * lam_f * ca.mtimes(jt.T, jt)
        else:
            term_hess = ca.hessian(lam_f * term + ca.dot(lam_t, term_rows), xn)[0]
        fns["term_hess"] = ca.Function(
            f"{prefix}_terminal_hess", [xn, *qt, lam_f, lam_t], [term_hess]
        )
        fns["term_jac"] = ca.Function(
            f"{prefix}_terminal_jac",
            [xn, *qt],
            [term, ca.gradient(term, xn), term_rows, ca.jacobian(term_rows, xn)],
        )

        nw = (n + 1) * nx + n * nu
        ng = n * nx + (n - 1) * nr + nt
        W, P = ca.MX.sym("x", nw), ca.MX.sym("p", layout.np)
        zs = ca.reshape(W[: n * nz], nz, n)
        xN = W[n * nz :]
        params = layout.stage_params(P)
        # a parameter of one column is every stage's; else column k is stage k's (k = N: the
        # terminal's)
        stage_q = [q if q.size2() == 1 else q[:, :n] for q in params]
        term_q = [q if q.size2() == 1 else q[:, n] for q in params]
        stage_args = (zs[:nx, :], zs[nx:, :], *stage_q)
        term_args = (xN, *term_q)

        # Hessian: one block per stage, then the terminal one
        LF, LG = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", ng)
        if gn:
            blocks = fns["hess"].map(n)(*stage_args, LF)
        else:
            # stage k >= 1: dynamics rows, then path rows; last the terminal stage's path rows
            later = ca.reshape(LG[nx : ng - nt], nx + nr, n - 1)
            lam_d = ca.horzcat(LG[:nx], later[:nx, :])
            lam_r = ca.horzcat(ca.MX.zeros(nr, 1), later[nx:, :])
            blocks = fns["hess"].map(n)(*stage_args, LF, lam_d, lam_r)
        hess = ca.diagcat(
            *ca.horzsplit(blocks, nz), fns["term_hess"](*term_args, LF, LG[ng - nt :])
        )
        self.hess_lag = ca.Function(
            f"{prefix}_hess_lag",
            [W, P, LF, LG],
            [hess],
            ["x", "p", "lam_f", "lam_g"],
            ["hess_gamma_x_x"],
        )

        # f, its gradient, g = (x_1 - F_0, x_2 - F_1, h_1, ...), its Jacobian
        c, gc, nx_, jn, rw, jr = fns["jac"].map(n)(*stage_args)
        tc, tg, trw, tjr = fns["term_jac"](*term_args)
        f = ca.sum2(c) + tc
        grad = ca.vertcat(ca.vec(gc), tg)
        jn_b, jr_b = ca.horzsplit(jn, nz), ca.horzsplit(jr, nz)
        g_parts, jac_rows = [], []
        eye = ca.MX(ca.DM.eye(nx))
        for k in range(n):
            g_parts.append(W[(k + 1) * nz : (k + 1) * nz + nx] - nx_[:, k])
            left, right = ca.MX(nx, k * nz), ca.MX(nx, nw - (k + 1) * nz - nx)
            jac_rows.append(ca.horzcat(left, -jn_b[k], eye, right))
            if k == 0:
                continue
            g_parts.append(rw[:, k])
            jac_rows.append(ca.horzcat(ca.MX(nr, k * nz), jr_b[k], ca.MX(nr, nw - (k + 1) * nz)))
        if nt:
            g_parts.append(trw)
            jac_rows.append(ca.horzcat(ca.MX(nt, n * nz), tjr))
        self.jac_fg = ca.Function(
            f"{prefix}_jac_fg",
            [W, P],
            [f, grad, ca.vertcat(*g_parts), ca.vertcat(*jac_rows)],
            ["x", "p"],
            ["f", "grad_f_x", "g", "jac_g_x"],
        )
        # the NLP itself (f, g) for sqpmethod's own evaluations (line search), from the stage
        # function itself (CasADi differentiates it once, for the multipliers)
        c0, nxt0, rw0, *_ = stage.map(n)(*stage_args)
        g0 = []
        for k in range(n):
            g0.append(W[(k + 1) * nz : (k + 1) * nz + nx] - nxt0[:, k])
            if k > 0:
                g0.append(rw0[:, k])
        tc0, trw0, *_ = terminal(*term_args)
        if nt:
            g0.append(trw0)
        self.fg = ca.Function(
            f"{prefix}_fg",
            [W, P],
            [ca.sum2(c0) + tc0, ca.vertcat(*g0)],
            ["x", "p"],
            ["f", "g"],
        )
        self.compiled = False
        if compile:  # the assembly with the stage functions inside, as one C file each
            (hess, ok_h), (jac, ok_j) = compiled(self.hess_lag), compiled(self.jac_fg)
            fg, ok_f = compiled(self.fg, reverse=True)
            self.compiled = ok_h and ok_j and ok_f
            if self.compiled:
                self.hess_lag, self.jac_fg, self.fg = hess, jac, fg
