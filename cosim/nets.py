"""Rebuild the scenario networks (``sumo_nets/<name>/<short>.net.xml``) with netconvert.

Every scenario folder holds exactly one netconvert configuration ``<short>.netccfg`` whose
paths are relative to the folder; its ``output-file`` names the committed network. A rebuild
runs ``netconvert -c <short>.netccfg`` with the output redirected to a temporary file beside the
target, then moves it into place with :func:`os.replace`, so a reader never sees half a file and
a failed build leaves the old network untouched.

netconvert writes a comment block at the top of every network (date, version, the options it
ran with, including the output path); :func:`nets_equal` ignores that block, so "the committed
network is up to date" means "a fresh build is identical below the header". The configurations
set every option that shapes the output (``offset.disable-normalization``,
``output.original-names false``, ...), and two builds of the same sources are byte-identical
below the header.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path

from cosim.errors import NetBuildError, ScenarioError
from sumo_nets import SCENARIO_FILE, SCENARIO_ROOT

__all__ = ["netconvert_binary", "netccfg_of", "rebuild_nets", "nets_equal", "stale_nets"]

NETCONVERT_TIMEOUT_S = 120.0
"""Wall-clock limit for one netconvert run [s]; the nets here build in well under 1 s."""

_HEADER_START = "<!-- generated on"
"""Start of the comment block netconvert writes at the top of every network file."""


def netconvert_binary() -> Path:
    """Path of the netconvert executable.

    Taken from the ``eclipse-sumo`` package (``sumo.SUMO_HOME/bin``), which the project pins,
    falling back to ``netconvert`` on ``PATH``.

    :raises NetBuildError: neither exists.
    """
    try:
        import sumo  # the eclipse-sumo wheel; imported here, not at module import
    except ImportError:
        sumo = None
    if sumo is not None:
        for exe in ("netconvert", "netconvert.exe"):
            candidate = Path(sumo.SUMO_HOME) / "bin" / exe
            if candidate.is_file() and os.access(candidate, os.X_OK):
                return candidate
    found = shutil.which("netconvert")
    if found is not None:
        return Path(found)
    raise NetBuildError(
        "netconvert not found: install the eclipse-sumo package or put netconvert on PATH"
    )


def netccfg_of(scenario: Path) -> Path:
    """The one ``*.netccfg`` in scenario folder ``scenario``.

    :raises NetBuildError: there is none or more than one.
    """
    found = sorted(scenario.glob("*.netccfg"))
    if len(found) != 1:
        raise NetBuildError(
            f"scenario '{scenario.name}': expected one *.netccfg in {scenario}, found {len(found)}"
        )
    return found[0]


def _output_name(cfg: Path, name: str) -> str:
    """File name of the network that netccfg ``cfg`` writes (its ``output-file`` value)."""
    try:
        root = ET.parse(cfg).getroot()
    except (ET.ParseError, OSError) as exc:
        raise NetBuildError(f"scenario '{name}': cannot read {cfg.name}: {exc}") from None
    node = root.find("./output/output-file")
    if node is None:
        node = root.find(".//output-file")
    value = node.get("value") if node is not None else None
    if not value or Path(value).name != value:
        raise NetBuildError(
            f"scenario '{name}': {cfg.name} must name its output-file as a plain file name"
        )
    return value


def _first_error_line(text: str) -> str:
    """The first line of netconvert's output that reports an error (else the first line)."""
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    for ln in lines:
        if ln.startswith("Error:"):
            return ln
    return lines[0] if lines else "no output"


def _build_one(name: str, scenario: Path, target_dir: Path) -> Path:
    """Run netconvert for one scenario, writing its network atomically into ``target_dir``.

    netconvert writes into a fresh ``.<net>.XXXX.partial/`` folder inside ``target_dir`` (same
    file system, so :func:`os.replace` is atomic; ``*.partial/`` is git-ignored should a killed
    run leave one behind). The temporary output path that netconvert records in its header
    comment is put back to the configured file name, so an in-place rebuild gives the same file
    as running ``netconvert -c <short>.netccfg`` in the folder, apart from the date.
    """
    cfg = netccfg_of(scenario)
    out_name = _output_name(cfg, name)
    target_dir.mkdir(parents=True, exist_ok=True)
    target = target_dir / out_name
    work = Path(tempfile.mkdtemp(prefix=f".{out_name}.", suffix=".partial", dir=target_dir))
    tmp = work / out_name
    cmd = [str(netconvert_binary()), "-c", cfg.name, "--output-file", str(tmp)]
    try:
        try:
            proc = subprocess.run(
                cmd,
                cwd=scenario,
                capture_output=True,
                text=True,
                timeout=NETCONVERT_TIMEOUT_S,
                check=False,
            )
        except subprocess.TimeoutExpired:
            raise NetBuildError(
                f"scenario '{name}': netconvert took longer than {NETCONVERT_TIMEOUT_S:.0f} s"
            ) from None
        except OSError as exc:
            raise NetBuildError(f"scenario '{name}': cannot run netconvert: {exc}") from None
        if proc.returncode != 0:
            first = _first_error_line(proc.stderr + "\n" + proc.stdout)
            raise NetBuildError(f"scenario '{name}': netconvert failed: {first}")
        if not tmp.is_file() or tmp.stat().st_size == 0:
            raise NetBuildError(f"scenario '{name}': netconvert wrote no network")
        text = tmp.read_text(encoding="utf-8")
        header_end = text.find("-->")
        recorded = f'<output-file value="{tmp}"/>'
        if 0 <= text.find(recorded) < header_end:
            text = text.replace(recorded, f'<output-file value="{out_name}"/>', 1)
            tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, target)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return target


def _names_under(root: Path) -> list[str]:
    return sorted(p.name for p in root.iterdir() if p.is_dir() and (p / SCENARIO_FILE).is_file())


def rebuild_nets(
    names: Sequence[str] | None = None,
    root: Path = SCENARIO_ROOT,
    out_dir: Path | None = None,
) -> list[Path]:
    """Rebuild the networks of the named scenarios (all under ``root`` when ``names`` is None).

    :param names: scenario folder names under ``root``.
    :param root: folder holding the scenario folders.
    :param out_dir: when given, write ``out_dir/<name>/<short>.net.xml`` and leave the
        scenario folders untouched; else replace the network in each scenario folder.
    :returns: paths of the written networks, in the order of ``names``.
    :raises ScenarioError: a name is not a scenario folder under ``root``.
    :raises NetBuildError: netconvert is missing or fails; the message names the scenario and
        netconvert's first error line.
    """
    root = Path(root)
    todo = _names_under(root) if names is None else list(names)
    for name in todo:
        if not name or Path(name).name != name or not (root / name / SCENARIO_FILE).is_file():
            raise ScenarioError(f"unknown scenario '{name}' (no {SCENARIO_FILE} under {root})")
    written = []
    for name in todo:
        target_dir = root / name if out_dir is None else Path(out_dir) / name
        written.append(_build_one(name, root / name, target_dir))
    return written


def _body(path: Path) -> str:
    """Text of network file ``path`` without the leading generated-by comment block."""
    text = Path(path).read_text(encoding="utf-8")
    decl = ""
    if text.startswith("<?xml"):
        end_decl = text.find("?>")
        if end_decl != -1:
            decl, text = text[: end_decl + 2], text[end_decl + 2 :]
    rest = text.lstrip()
    if rest.startswith(_HEADER_START):
        end = rest.find("-->")
        if end != -1:
            text = rest[end + 3 :]
    return decl + text


def nets_equal(a: Path, b: Path) -> bool:
    """Whether two ``.net.xml`` files are identical apart from netconvert's leading
    generated-by comment block (which holds a date, the version and the paths it ran with).

    :raises OSError: a file cannot be read.
    """
    return _body(Path(a)) == _body(Path(b))


def stale_nets(names: Sequence[str] | None = None, root: Path = SCENARIO_ROOT) -> list[str]:
    """Scenarios whose committed network differs from a fresh build of its sources.

    Builds into a temporary folder; the committed files are not touched.

    :raises ScenarioError, NetBuildError: as :func:`rebuild_nets`.
    """
    root = Path(root)
    todo = _names_under(root) if names is None else list(names)
    stale = []
    with tempfile.TemporaryDirectory(prefix="cosim-nets-") as tmp:
        for name, fresh in zip(todo, rebuild_nets(todo, root=root, out_dir=Path(tmp))):
            committed = root / name / fresh.name
            if not committed.is_file() or not nets_equal(committed, fresh):
                stale.append(name)
    return stale
