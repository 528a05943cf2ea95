"""Issue 22, the BLASFEO of casadi's hpipm plugin (opt-in, `bench_qp_floor.py --blasfeo PREFIX`,
`scripts/build_blasfeo.sh`): the wheel's library is the one loaded by default; a child started
with PREFIX/lib on LD_LIBRARY_PATH loads PREFIX's (the plugin's RUNPATH does not override it),
which the comparison checks in every child; the same library gives the same solutions bit for
bit; the build script refuses what it cannot build. A build itself (it needs BLASFEO's source,
which CI cannot fetch) is checked where it is made: `scripts/check_blasfeo.py PREFIX` (the
kernels hpipm calls, against numpy) and `bench_qp_floor.py --blasfeo PREFIX` (the library each
child loaded, the statuses and the solutions' closeness)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import casadi
import numpy as np
import pytest
from exp1_helpers import arc_reference, ego_state, request

from planners.ca_mpc.cycle import prepare
from planners.ca_mpc.local import cold_start
from planners.ca_mpc.problem import LocalSolver
from planners.ca_mpc.settings import CaMpcSettings, CaMpcWeights

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
import bench_qp_floor as bq  # noqa: E402

sys.path.insert(0, str(ROOT / "scripts"))
import check_blasfeo  # noqa: E402

WHEEL = Path(casadi.__file__).resolve().parent
SCRIPT = ROOT / "scripts" / "build_blasfeo.sh"


@pytest.fixture(scope="module")
def cfg():
    return CaMpcSettings(v_ref_from_target=True)


@pytest.fixture(scope="module")
def problems(cfg):
    """Three problems as `bench_ca_mpc._Recorder` records them ((solve args, success, retry)):
    a cold start on an arc at two speeds, and one warm-started from the first's solution."""
    solver = LocalSolver(cfg)
    out = []
    for speed in (8.0, 5.0):
        req = request(0.0, ego_state(0.0, 0.3, 0.0, speed), arc_reference(40.0), 8.0)
        cyc = prepare(req, cfg, CaMpcWeights(), solver.layout, [], None)
        args = (cyc.params, cyc.x_init, cold_start(cyc, solver.layout), None, None, cyc.s_max)
        res = solver.solve(*args)
        out.append((args, res.success, True))
    args0 = out[0][0]
    res = solver.solve(*args0)
    out.append(((args0[0], args0[1], res.w, res.lam_g, res.lam_x, args0[5]), res.success, False))
    return out


def test_the_wheels_library_is_loaded_by_default(cfg, problems):
    """In this process (no LD_LIBRARY_PATH entry of a built library), the hpipm plugin's
    libblasfeo and libhpipm are the wheel's."""
    if any(
        any(Path(d).glob("libblasfeo.so*"))
        for d in os.environ.get("LD_LIBRARY_PATH", "").split(":")
        if d
    ):
        pytest.skip("this test process was started with a libblasfeo on LD_LIBRARY_PATH")
    LocalSolver(cfg).solve(*problems[0][0])
    got = bq.mapped()
    assert [Path(f).parent for f in got["libblasfeo"]] == [WHEEL]
    assert [Path(f).parent for f in got["libhpipm"]] == [WHEEL]


def test_library_env(tmp_path):
    """A prefix goes first on LD_LIBRARY_PATH; the wheel's environment drops the entries that
    hold a libblasfeo and keeps the others."""
    lib = tmp_path / "lib"
    lib.mkdir()
    (lib / "libblasfeo.so.0").write_bytes(b"")
    other = tmp_path / "other"
    other.mkdir()
    old = os.environ.get("LD_LIBRARY_PATH")
    try:
        os.environ["LD_LIBRARY_PATH"] = f"{lib}:{other}"
        assert bq.library_env(None)["LD_LIBRARY_PATH"] == str(other)
        os.environ["LD_LIBRARY_PATH"] = str(lib)
        assert "LD_LIBRARY_PATH" not in bq.library_env(None)
        os.environ["LD_LIBRARY_PATH"] = str(other)
        env = bq.library_env(str(tmp_path))
        assert env["LD_LIBRARY_PATH"] == f"{lib.resolve()}:{other}"
    finally:
        if old is None:
            os.environ.pop("LD_LIBRARY_PATH", None)
        else:
            os.environ["LD_LIBRARY_PATH"] = old


def test_a_prefix_without_a_library_is_refused(cfg, problems, tmp_path):
    with pytest.raises(bq.LibraryError, match="libblasfeo.so.0 not found"):
        bq.compare_libraries(cfg, problems, str(tmp_path), repeats=1, rounds=1)


@pytest.mark.slow
def test_a_copy_of_the_wheels_library_is_loaded_and_gives_the_same_solutions(
    cfg, problems, tmp_path
):
    """PREFIX/lib holding a copy of the wheel's libblasfeo: the "built" children load the copy
    (checked by compare_libraries from their /proc/self/maps, and here), the wheel's children
    the wheel's, and every solution is bit for bit the same across libraries and rounds."""
    lib = tmp_path / "lib"
    lib.mkdir()
    shutil.copy(WHEEL / "libblasfeo.so.0", lib / "libblasfeo.so.0")
    res = bq.compare_libraries(cfg, problems, str(tmp_path), repeats=1, rounds=2)
    for maps in res["built"]["maps"]:
        assert maps["libblasfeo"] == [str(lib / "libblasfeo.so.0")]
        assert [Path(f).parent for f in maps["libhpipm"]] == [WHEEL]
    for maps in res["wheel"]["maps"]:
        assert [Path(f).parent for f in maps["libblasfeo"]] == [WHEEL]
    assert res["wheel"]["same_rounds"] and res["built"]["same_rounds"]
    c = bq.closeness(res["wheel"]["results"], res["built"]["results"])
    assert c["identical"] == c["n"] == len(problems)
    assert c["dw_max"] == 0.0
    for name in ("wheel", "built"):
        assert len(res[name]["per"]) == len(problems)
        assert all(r["n_QP"] >= 1 and r["QP"] > 0 for r in res[name]["per"])


def test_closeness_counts_differences():
    a = [(np.zeros(3), np.zeros(2), "ok"), (np.ones(3), np.zeros(2), "ok")]
    b = [(np.zeros(3), np.zeros(2), "ok"), (np.ones(3) + 1e-9, np.zeros(2), "fail")]
    c = bq.closeness(a, b)
    assert c["identical"] == 1 and c["n"] == 2 and c["status_differs"] == 1
    assert c["dw_max"] == pytest.approx(1e-9, rel=1e-3)


def test_the_build_script_refuses_what_it_cannot_build(tmp_path):
    """Syntax, a missing PREFIX, an unknown argument, an unsupported TARGET, the TARGET measured
    to give wrong solutions (X64_AMD_BULLDOZER): exit 2 with one line, nothing built."""
    assert subprocess.run(["bash", "-n", str(SCRIPT)]).returncode == 0
    for argv, msg in (
        ([], "usage"),
        ([str(tmp_path / "p"), "--nope"], "unknown argument --nope"),
        ([str(tmp_path / "p"), "--target", "ARMV8A_APPLE_M1"], "unsupported --target"),
        ([str(tmp_path / "p"), "--target", "X64_AMD_BULLDOZER"], "wrong hpipm solutions"),
    ):
        r = subprocess.run(["bash", str(SCRIPT), *argv], capture_output=True, text=True)
        assert r.returncode == 2 and msg in r.stderr, (argv, r.stderr)
    assert not (tmp_path / "p").exists()


@pytest.mark.slow
def test_the_kernel_check_of_a_copy_of_the_wheels_library(tmp_path):
    """scripts/check_blasfeo.py on a copy of the wheel's libblasfeo (its own ctypes handle):
    every routine errs exactly as the wheel's does, and the numpy references are right (the
    products, the Cholesky factorisations and the solves within 1e-12 on the wheel's)."""
    lib = tmp_path / "lib"
    lib.mkdir()
    shutil.copy(WHEEL / "libblasfeo.so.0", lib / "libblasfeo.so.0")
    res = check_blasfeo.compare(lib / "libblasfeo.so.0")
    assert set(res) == set(check_blasfeo.ROUTINES)
    for name, r in res.items():
        assert r["built"] == r["wheel"], name
    for name in ("dgemm_nt", "dgemm_nn", "dsyrk_dpotrf_ln_mn", "dpotrf_l_mn", "dtrsm_rltn"):
        assert res[name]["wheel"][0] < 1e-12, (name, res[name]["wheel"])
