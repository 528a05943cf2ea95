"""The helpers defined once and shared across packages: `v2x.angles.wrap_angle`,
`hdmap.geometry` (smoothstep, turn_offset), `planners.vehicle.footprint`, `planners.nlp_options`, gravity; and
the import layering that lets every package use them (v2x at the bottom)."""

import ast
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from hdmap.geometry import smoothstep, turn_offset
from planners import nlp_options
from planners.vehicle.footprint import CORNERS, cog_to_centre, corner_offsets, footprint_corners
from v2x.angles import TAU, wrap_angle, wrap_angles

ROOT = Path(__file__).resolve().parents[1]
angles = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False)


def _old_wrap(a: float) -> float:
    """The copies replaced (cosim.control, v2x.cam_service, v2x.cpm_service, v2x.codec_uper)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@given(angles)
def test_wrap_angle_is_in_the_half_open_interval_and_equal_modulo_two_pi(a):
    r = wrap_angle(a)
    assert -math.pi <= r < math.pi
    assert abs(math.remainder(r - a, TAU)) <= 1e-12 * max(1.0, abs(a))


@given(angles)
def test_wrap_angle_is_the_replaced_formula_bit_for_bit(a):
    old = _old_wrap(a)
    assert wrap_angle(a) == old or (old == math.pi and wrap_angle(a) == -math.pi)


def test_wrap_angle_edges_and_re_exports():
    below = math.nextafter(-math.pi, -math.inf)
    assert _old_wrap(below) == math.pi and wrap_angle(below) == -math.pi
    assert wrap_angle(math.pi) == -math.pi and wrap_angle(-math.pi) == -math.pi
    assert wrap_angle(0.0) == 0.0 and wrap_angle(3 * math.pi) == pytest.approx(-math.pi)
    import cosim.control
    import v2x.cam_service

    assert cosim.control.wrap_angle is wrap_angle and v2x.cam_service.wrap_angle is wrap_angle


@given(st.lists(angles, min_size=1, max_size=20))
def test_wrap_angles_is_wrap_angle_elementwise(values):
    assert wrap_angles(values).tolist() == [wrap_angle(a) for a in values]


@given(angles, st.floats(min_value=-100.0, max_value=100.0))
def test_turn_offset_brings_an_angle_within_pi_of_the_reference(raw, ref):
    k = float(turn_offset(raw, ref))
    assert k == TAU * round(k / TAU)  # whole turns
    assert abs(raw + k - ref) <= math.pi + 1e-9 * max(1.0, abs(raw))


# -- smoothstep --------------------------------------------------------------------------------
def test_smoothstep_endpoints_and_clipping():
    assert smoothstep(0.0) == 0.0 and smoothstep(1.0) == 1.0 and smoothstep(0.5) == 0.5
    assert smoothstep([-3.0, -1e-300]).tolist() == [0.0, 0.0]
    assert smoothstep([1.0 + 1e-12, 7.0]).tolist() == [1.0, 1.0]
    h = 1e-6  # zero slope at both ends
    assert smoothstep(h) / h < 1e-5 and (1.0 - smoothstep(1.0 - h)) / h < 1e-5


@given(st.floats(min_value=-0.5, max_value=1.5))
def test_smoothstep_is_symmetric_and_the_cubic(u):
    assert smoothstep(1.0 - u) == pytest.approx(1.0 - smoothstep(u), abs=1e-15)
    v = min(max(u, 0.0), 1.0)
    assert smoothstep(u) == pytest.approx(3 * v**2 - 2 * v**3, abs=1e-15)


@given(st.lists(st.floats(min_value=-1.0, max_value=2.0), min_size=2, max_size=50))
def test_smoothstep_is_monotone(us):
    w = smoothstep(np.sort(us))
    assert np.all(np.diff(w) >= 0.0) and np.all((w >= 0.0) & (w <= 1.0))


# -- footprint ---------------------------------------------------------------------------------
sizes = st.floats(min_value=0.1, max_value=20.0)
coords = st.floats(min_value=-1e4, max_value=1e4)


@given(coords, coords, st.floats(min_value=-10.0, max_value=10.0), sizes, sizes)
def test_footprint_corners_match_the_closed_form(cx, cy, h, length, width):
    px, py = footprint_corners(cx, cy, h, length, width)
    assert px.shape == py.shape == (1, 4)
    c, s = math.cos(h), math.sin(h)
    for k, (f, l) in enumerate(((1, 1), (-1, 1), (-1, -1), (1, -1))):  # FL, RL, RR, FR
        lon, lat = f * length / 2, l * width / 2
        assert px[0, k] == pytest.approx(cx + lon * c - lat * s, abs=1e-9)
        assert py[0, k] == pytest.approx(cy + lon * s + lat * c, abs=1e-9)
    x, y = px[0] - cx, py[0] - cy  # counter-clockwise: positive shoelace area L W
    area = 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    assert area == pytest.approx(length * width, rel=1e-9)


def test_footprint_corners_vectorise_and_close_and_give_the_cosim_rectangles():
    from cosim.geometry import rectangles

    px, py = footprint_corners([0.0, 10.0], [0.0, 5.0], [0.0, math.pi / 2], 4.0, [2.0, 1.0], True)
    assert px.shape == (2, 5) and (px[:, 0] == px[:, 4]).all() and (py[:, 0] == py[:, 4]).all()
    assert px[0].tolist() == [2.0, -2.0, -2.0, 2.0, 2.0]
    assert py[0].tolist() == [1.0, 1.0, -1.0, -1.0, 1.0]
    polys = rectangles([0.0, 10.0], [0.0, 5.0], [0.0, math.pi / 2], 4.0, [2.0, 1.0])
    assert [p.area for p in polys] == pytest.approx([8.0, 4.0])
    ring = np.asarray(polys[1].exterior.coords)
    assert ring[:, 0].tolist() == px[1].tolist() and ring[:, 1].tolist() == py[1].tolist()


@given(sizes, sizes, st.floats(min_value=-3.0, max_value=3.0))
def test_corner_offsets_are_the_unit_corners_scaled_and_shifted(length, width, d):
    off = corner_offsets(length, width, d)
    assert off == tuple((d + fx * length, fy * width) for fx, fy in CORNERS.tolist())
    (fl_x, fl_y), (rl_x, _), (_, rr_y), _ = off
    assert fl_x == d + length / 2 and rl_x == d - length / 2  # the MPCC's front / rear, exactly
    assert fl_y == width / 2 and rr_y == -width / 2


@given(sizes, sizes)
def test_cog_to_centre_is_the_old_formulas_bit_for_bit(cog_to_front, length):
    from planners.models import VehicleParams

    d = cog_to_centre(cog_to_front, length)
    assert d == cog_to_front - length / 2.0 == cog_to_front - 0.5 * length
    p = VehicleParams()
    assert p.cog_to_centre == p.cog_to_front - p.length / 2.0


# -- solver options, gravity, layering ---------------------------------------------------------
def test_nlp_option_builders_are_quiet_and_fresh():
    a = nlp_options.ipopt(10, 1e-4, 1e-2, 3, **nlp_options.IPOPT_WARM_START)
    assert a["print_time"] is False and a["ipopt"]["print_level"] == 0
    assert a["ipopt"]["warm_start_init_point"] == "yes"
    a["ipopt"]["max_iter"] = 99
    assert nlp_options.ipopt(10, 1e-4, 1e-2, 3)["ipopt"]["max_iter"] == 10
    q = nlp_options.sqpmethod("qrqp", nlp_options.QRQP_QUIET, 5, tol_pr=1e-6)
    assert q["error_on_fail"] is False and q["qpsol_options"]["error_on_fail"] is False
    assert q["qpsol_options"]["print_iter"] is False and q["tol_pr"] == 1e-6
    assert "error_on_fail" not in nlp_options.QRQP_QUIET
    f = nlp_options.fatrop(7, [True, False])
    assert f["fatrop"]["max_iter"] == 7 and f["equality"] == [True, False]


def test_gravity_is_defined_once():
    import cosim.plant
    import planners.vehicle.params

    assert cosim.plant.G is planners.vehicle.params.G == 9.81


def test_the_shared_helpers_load_without_casadi():
    code = (
        "import sys; import v2x.angles, hdmap.geometry, planners.vehicle.footprint, "
        "planners.vehicle.params, planners.nlp_options, cosim.geometry, cosim.plant; "
        "assert 'casadi' not in sys.modules, 'casadi imported'"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


def _imports(package: str) -> set[str]:
    """Top-level first-party packages imported anywhere in `package`."""
    first = {"cosim", "planners", "v2x", "hdmap", "perception"}
    out = set()
    for f in (ROOT / package).rglob("*.py"):
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                out.add(node.module.split(".")[0])
            elif isinstance(node, ast.Import):
                out.update(a.name.split(".")[0] for a in node.names)
    return out & first - {package}


def test_layering_v2x_at_the_bottom():
    assert _imports("v2x") == set()
    assert _imports("hdmap") == set()
    assert _imports("perception") <= {"v2x", "hdmap"}
    assert _imports("planners") <= {"v2x", "hdmap"}
