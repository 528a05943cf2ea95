"""Check a built BLASFEO before use: double-precision routines that hpipm calls, on random inputs
of the sizes of the CA-MPC's QPs (1 to 21 rows / columns / inner dimension), computed by the
built library and by the casadi wheel's (each its own ctypes handle) and compared with numpy.
Rounding errors are about 1e-16 relative; a wrong kernel shows as far more. Exit status 1
when a routine of the built library errs by more than `--tol` (relative to the result's largest
entry) at a shape hpipm calls it with (`HPIPM_SHAPES`); errors elsewhere, and the wheel's, are
printed.

Found with it (BLASFEO fb39d77):
- X64_AMD_BULLDOZER: `blasfeo_dsyrk_dpotrf_ln_mn` wrong for n >= 3 (errors 1e-4 to 4e-2);
- X64_INTEL_HASWELL: `blasfeo_dsyrk_dpotrf_ln_mn` wrong for n = 4 and 17 <= m <= 20 only
  (scan of m, n <= 24); hpipm calls it with m = n + 1 only, so never there;
- GENERIC (the wheel's) and X64_AMD_BULLDOZER: `blasfeo_dtrsv_ltn_mn` (out of place) wrong at
  m = 4, n = 3; HASWELL and SANDY_BRIDGE right there (hpipm calls it with (nu + nx, nu)).

Usage: python scripts/check_blasfeo.py PREFIX [--tol 1e-10]
"""

from __future__ import annotations

import argparse
import ctypes as C
import itertools
import sys
from pathlib import Path

import numpy as np

I, D, P = C.c_int, C.c_double, C.c_void_p
SIZES = (1, 2, 3, 4, 5, 7, 10, 13, 18, 21)
LOWER = ("dsyrk_dpotrf_ln_mn", "dpotrf_l_mn", "dtrsv_lnn_mn", "dtrsv_ltn_mn")
"""Routines of an m x n lower-trapezoidal result (n <= m)."""
NO_K = (
    "dpotrf_l_mn",
    "dtrsm_rltn",
    "dtrmm_rlnn",
    "dgemv_n",
    "dgemv_t",
    "dgemv_nt",
    "dtrsv_lnn_mn",
    "dtrsv_ltn_mn",
)
HPIPM_SHAPES = {"dsyrk_dpotrf_ln_mn": lambda m, n, k: m == n + 1}
"""The shapes hpipm 5aac723 calls a routine with, where it calls it with fewer than all: the
Riccati factorisation is always SYRK_POTRF_LN_MN(nu+nx+1, nu+nx, ...) (ocp_qp, tree_ocp_qp;
dense_qp: (nv+1, nv)). An error outside them is printed, not failed on."""
ROUTINES = (
    "dgemm_nt",
    "dgemm_nn",
    "dsyrk_ln_mn",
    "dsyrk_dpotrf_ln_mn",
    "dpotrf_l_mn",
    "dtrsm_rltn",
    "dtrmm_rlnn",
    "dgemv_n",
    "dgemv_t",
    "dgemv_nt",
    "dtrsv_lnn_mn",
    "dtrsv_ltn_mn",
)


def wheel_library() -> Path:
    import casadi

    return Path(casadi.__file__).resolve().parent / "libblasfeo.so.0"


class Lib:
    """One BLASFEO (ctypes); matrices and vectors through blasfeo_allocate_* (EXT_DEP)."""

    def __init__(self, path: Path) -> None:
        self.c = C.CDLL(str(path))

    def mat(self, a: np.ndarray):
        s = C.create_string_buffer(64)  # struct blasfeo_dmat is 48 bytes
        m, n = a.shape
        self.c.blasfeo_allocate_dmat(I(m), I(n), s)
        a = np.asfortranarray(a, dtype=float)
        self.c.blasfeo_pack_dmat(I(m), I(n), a.ctypes.data_as(P), I(max(m, 1)), s, I(0), I(0))
        return s

    def unmat(self, s, m: int, n: int) -> np.ndarray:
        out = np.zeros((m, n), order="F")
        self.c.blasfeo_unpack_dmat(I(m), I(n), s, I(0), I(0), out.ctypes.data_as(P), I(max(m, 1)))
        return out

    def vec(self, x: np.ndarray):
        s = C.create_string_buffer(64)
        x = np.ascontiguousarray(x, dtype=float)
        self.c.blasfeo_allocate_dvec(I(x.size), s)
        self.c.blasfeo_pack_dvec(I(x.size), x.ctypes.data_as(P), I(1), s, I(0))
        return s

    def unvec(self, s, m: int) -> np.ndarray:
        out = np.zeros(m)
        self.c.blasfeo_unpack_dvec(I(m), s, I(0), out.ctypes.data_as(P), I(1))
        return out


def _spd(rng, n: int) -> np.ndarray:
    a = rng.standard_normal((n, n))
    return a @ a.T + n * np.eye(n)


def data(rng) -> dict:
    """Random inputs for one (m, n, k): general matrices, an SPD matrix, vectors."""
    return {
        "A": rng.standard_normal((25, 25)),
        "B": rng.standard_normal((25, 25)),
        "C": rng.standard_normal((25, 25)),
        "S": _spd(rng, 25),
        "x": rng.standard_normal(25),
        "y": rng.standard_normal(25),
    }


def run(lib: Lib, name: str, m: int, n: int, k: int, d: dict) -> np.ndarray:
    """One routine on `lib`: its result as a numpy array."""
    f = getattr(lib.c, "blasfeo_" + name)
    A, B, S, x, y = d["A"], d["B"], d["S"], d["x"], d["y"]
    z = lib.mat(np.zeros((m, n)))
    if name in ("dgemm_nt", "dgemm_nn", "dsyrk_ln_mn"):
        b = B[:k, :n] if name == "dgemm_nn" else B[:n, :k]
        sa, sb, sc = lib.mat(A[:m, :k]), lib.mat(b), lib.mat(d["C"][:m, :n])
        f(
            I(m),
            I(n),
            I(k),
            D(0.7),
            sa,
            I(0),
            I(0),
            sb,
            I(0),
            I(0),
            D(0.3),
            sc,
            I(0),
            I(0),
            z,
            I(0),
            I(0),
        )
        out = lib.unmat(z, m, n)
        return np.tril(out) if name == "dsyrk_ln_mn" else out
    if name == "dsyrk_dpotrf_ln_mn":
        sa, sb, sc = lib.mat(0.1 * A[:m, :k]), lib.mat(0.1 * A[:n, :k]), lib.mat(S[:m, :n])
        f(I(m), I(n), I(k), sa, I(0), I(0), sb, I(0), I(0), sc, I(0), I(0), z, I(0), I(0))
        return np.tril(lib.unmat(z, m, n))
    if name == "dpotrf_l_mn":
        f(I(m), I(n), lib.mat(S[:m, :n]), I(0), I(0), z, I(0), I(0))
        return np.tril(lib.unmat(z, m, n))
    if name in ("dtrsm_rltn", "dtrmm_rlnn"):
        sl, sb = lib.mat(np.tril(S[:n, :n])), lib.mat(B[:m, :n])
        f(I(m), I(n), D(1.0), sl, I(0), I(0), sb, I(0), I(0), z, I(0), I(0))
        return lib.unmat(z, m, n)
    if name in ("dgemv_n", "dgemv_t"):
        nx, ny = (n, m) if name == "dgemv_n" else (m, n)
        sx, sy, sz = lib.vec(x[:nx]), lib.vec(y[:ny]), lib.vec(np.zeros(ny))
        f(I(m), I(n), D(0.7), lib.mat(A[:m, :n]), I(0), I(0), sx, I(0), D(0.3), sy, I(0), sz, I(0))
        return lib.unvec(sz, ny)
    if name == "dgemv_nt":
        sxn, sxt, syn, syt = lib.vec(x[:n]), lib.vec(y[:m]), lib.vec(y[:m]), lib.vec(x[:n])
        szn, szt = lib.vec(np.zeros(m)), lib.vec(np.zeros(n))
        f(
            I(m), I(n), D(0.7), D(0.4), lib.mat(A[:m, :n]), I(0), I(0), sxn, I(0), sxt, I(0),
            D(0.3), D(0.2), syn, I(0), syt, I(0), szn, I(0), szt, I(0),
        )  # fmt: skip
        return np.concatenate([lib.unvec(szn, m), lib.unvec(szt, n)])
    if name in ("dtrsv_lnn_mn", "dtrsv_ltn_mn"):
        sz = lib.vec(np.zeros(m))
        f(I(m), I(n), lib.mat(np.tril(S[:m, :n])), I(0), I(0), lib.vec(x[:m]), I(0), sz, I(0))
        return lib.unvec(sz, m)
    raise ValueError(name)


def reference(name: str, m: int, n: int, k: int, d: dict) -> np.ndarray:
    """What `run` computes, in numpy (BLASFEO's definitions of the routines)."""
    A, B, S, x, y = d["A"], d["B"], d["S"], d["x"], d["y"]
    if name == "dgemm_nt":
        return 0.7 * A[:m, :k] @ B[:n, :k].T + 0.3 * d["C"][:m, :n]
    if name == "dgemm_nn":
        return 0.7 * A[:m, :k] @ B[:k, :n] + 0.3 * d["C"][:m, :n]
    if name == "dsyrk_ln_mn":
        return np.tril(0.7 * A[:m, :k] @ B[:n, :k].T + 0.3 * d["C"][:m, :n])
    if name in ("dsyrk_dpotrf_ln_mn", "dpotrf_l_mn"):
        M = S[:m, :n].copy()
        if name == "dsyrk_dpotrf_ln_mn":
            M += (0.1 * A[:m, :k]) @ (0.1 * A[:n, :k]).T
        L = np.linalg.cholesky(M[:n, :n])
        return np.tril(np.vstack([L, np.linalg.solve(L, M[n:, :n].T).T]))
    if name == "dtrsm_rltn":
        return np.linalg.solve(np.tril(S[:n, :n]), B[:m, :n].T).T
    if name == "dtrmm_rlnn":
        return B[:m, :n] @ np.tril(S[:n, :n])
    if name == "dgemv_n":
        return 0.7 * A[:m, :n] @ x[:n] + 0.3 * y[:m]
    if name == "dgemv_t":
        return 0.7 * A[:m, :n].T @ x[:m] + 0.3 * y[:n]
    if name == "dgemv_nt":
        a = A[:m, :n]
        return np.concatenate([0.7 * a @ x[:n] + 0.3 * y[:m], 0.4 * a.T @ y[:m] + 0.2 * x[:n]])
    if name in ("dtrsv_lnn_mn", "dtrsv_ltn_mn"):
        a, xm = np.tril(S[:m, :n]), x[:m]
        z = xm.copy()
        if name == "dtrsv_lnn_mn":  # z[:n] = inv(A[:n, :n]) x[:n], z[n:] = x[n:] - A[n:] z[:n]
            z[:n] = np.linalg.solve(a[:n, :n], xm[:n])
            z[n:] = xm[n:] - a[n:, :n] @ z[:n]
        else:  # z[:n] = inv(A[:n, :n]') (x[:n] - A[n:]' x[n:]), z[n:] = x[n:]
            z[:n] = np.linalg.solve(a[:n, :n].T, xm[:n] - a[n:, :n].T @ xm[n:])
        return z
    raise ValueError(name)


def compare(built: Path, wheel: Path | None = None, seed: int = 0) -> dict[str, dict]:
    """routine -> {"built": ..., "wheel": ...}, each (largest relative error against the numpy
    reference, at (m, n, k), the (m, n, k) above 1e-10)."""
    libs = {"built": Lib(built), "wheel": Lib(wheel or wheel_library())}
    rng = np.random.default_rng(seed)
    out = {}
    for name in ROUTINES:
        worst = {w: [0.0, None, []] for w in libs}
        for m, n, k in itertools.product(SIZES, SIZES, SIZES):
            if name in LOWER and n > m or name in NO_K and k != 1:
                continue
            d = data(rng)
            ref = reference(name, m, n, k, d)
            scale = max(1.0, float(np.max(np.abs(ref))))
            for w, lib in libs.items():
                err = float(np.max(np.abs(run(lib, name, m, n, k, d) - ref))) / scale
                if err > 1e-10:
                    worst[w][2].append((m, n, k))
                if err > worst[w][0]:
                    worst[w][:2] = [err, (m, n, k)]
        out[name] = {w: tuple(v) for w, v in worst.items()}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("prefix", help="a scripts/build_blasfeo.sh PREFIX (PREFIX/lib/libblasfeo.so.0)")
    ap.add_argument("--tol", type=float, default=1e-10)
    args = ap.parse_args(argv)
    built = Path(args.prefix, "lib", "libblasfeo.so.0")
    if not built.exists():
        print(f"check_blasfeo: {built} not found", file=sys.stderr)
        return 2
    res = compare(built)
    bad = []
    for name, r in res.items():
        cols = []
        for w in ("built", "wheel"):
            err, _, wrong = r[w]
            used = [s for s in wrong if HPIPM_SHAPES.get(name, lambda *a: True)(*s)]
            if w == "built" and used:
                bad.append(name)
            note = ""
            if wrong:
                note = f" WRONG at {len(wrong)} sizes, e.g. (m, n, k) {wrong[:3]}"
                note += (
                    f", {len(used)} of them shapes hpipm calls"
                    if used
                    else ", none a shape hpipm calls"
                )
            cols.append(f"{w} {err:.1e}{note}")
        print(f"{name:<20} largest relative error: " + "; ".join(cols))
    verdict = (
        f"wrong at shapes hpipm calls: {', '.join(bad)}"
        if bad
        else "right at the shapes hpipm calls"
    )
    print(f"{built}: {verdict}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
