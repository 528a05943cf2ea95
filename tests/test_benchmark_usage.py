"""Every benchmark's docstring usage line matches its argparse options and defaults; every
benchmark offers `--quick` and `--json` for `benchmarks/run_all.py`. The scripts are parsed
(`ast`), not run."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"
SCRIPTS = sorted(BENCH.glob("bench_*.py"))
OPTION = re.compile(r"\[(--[\w-]+)(?: ([^\]]+))?\]")
COMMON = {"--quick": ("store_true", None), "--json": (None, None)}
"""What `verdict.add_arguments` adds."""


def options(tree: ast.Module) -> dict[str, tuple[str | None, object]]:
    """option -> (action, default) of every `add_argument("--x", ...)` call in the script."""
    out: dict[str, tuple[str | None, object]] = {}
    for node in ast.walk(tree):
        if not (isinstance(node, ast.Call) and getattr(node.func, "attr", "") == "add_argument"):
            continue
        flags = [a.value for a in node.args if isinstance(a, ast.Constant)]
        kw = {k.arg: k.value for k in node.keywords}
        action = kw["action"].value if "action" in kw else None
        default = ast.literal_eval(kw["default"]) if "default" in kw else None
        for f in flags:
            if isinstance(f, str) and f.startswith("--"):
                out[f] = (action, default)
    if any(
        isinstance(n, ast.Call) and getattr(n.func, "id", "") == "add_arguments"
        for n in ast.walk(tree)
    ):
        out.update(COMMON)
    return out


def usage(doc: str, name: str) -> list[tuple[str, str | None]]:
    """The [--option VALUE] tokens of the docstring's `python benchmarks/NAME` line."""
    lines = [ln for ln in doc.splitlines() if f"python benchmarks/{name}" in ln]
    assert len(lines) == 1, f"{name}: {len(lines)} usage lines in the docstring"
    return OPTION.findall(lines[0])


def same(text: str, default: object) -> bool:
    if isinstance(default, (int, float)) and not isinstance(default, bool):
        try:
            return float(text) == float(default)
        except ValueError:
            return False
    return text == str(default)


def test_there_are_benchmarks():
    assert len(SCRIPTS) >= 9


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_usage_line_matches_argparse(script):
    tree = ast.parse(script.read_text())
    doc = ast.get_docstring(tree) or ""
    opts = options(tree)
    used = dict(usage(doc, script.name))
    assert set(used) == set(opts), (
        f"in the usage line only: {sorted(set(used) - set(opts))}; "
        f"in argparse only: {sorted(set(opts) - set(used))}"
    )
    for flag, value in used.items():
        action, default = opts[flag]
        if action in ("store_true", "store_false"):
            assert not value, f"{flag} is a switch, the usage line gives it a value {value!r}"
        elif value and value.split()[0].isupper():  # a metavar (FILE, NAME ...): no default
            assert default is None, f"{flag}: usage shows {value!r}, argparse defaults {default!r}"
        else:
            assert value, f"{flag} takes a value: the usage line must show its default"
            assert same(value, default), f"{flag}: usage says {value!r}, argparse {default!r}"


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_every_benchmark_offers_quick_and_json(script):
    opts = options(ast.parse(script.read_text()))
    assert "--quick" in opts and "--json" in opts


def test_usage_check_catches_a_wrong_default():
    src = (
        '"""x\n\n    python benchmarks/bench_x.py [--n 3]\n"""\nap.add_argument("--n", default=4)\n'
    )
    tree = ast.parse(src)
    ((flag, value),) = usage(ast.get_docstring(tree), "bench_x.py")
    assert flag == "--n" and not same(value, options(tree)["--n"][1])
