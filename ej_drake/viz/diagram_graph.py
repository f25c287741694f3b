"""Pictures of Drake Diagrams: ``GetGraphvizString`` rendered by Graphviz ``dot``.

:func:`save_diagram_picture` writes ``<stem>.dot`` (always), ``<stem>.png`` (the
top level, subdiagrams as boxes with their ports: readable at a glance) and
``<stem>_full.svg`` (every level, for zooming). Without ``dot`` (Graphviz; Debian
package ``graphviz``) only the .dot file is written and the result says why.
"""

from __future__ import annotations

import dataclasses
import shutil
import subprocess
from pathlib import Path
from typing import Optional


@dataclasses.dataclass
class DiagramPicture:
    """Files written for one diagram (None where not written) and why not."""

    dot: Path
    png: Optional[Path] = None
    svg: Optional[Path] = None
    note: str = ""


def _render(dot_exe: str, source: Path, target: Path, fmt: str, timeout: float) -> None:
    proc = subprocess.run(
        [dot_exe, f"-T{fmt}", str(source), "-o", str(target)],
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    if proc.returncode != 0 or not target.is_file():
        raise RuntimeError(f"dot -T{fmt} {source} failed ({proc.returncode}): {proc.stderr}")


def save_diagram_picture(
    diagram,
    stem: Path,
    max_depth: int = 1,
    full_svg: bool = True,
    dot_exe: Optional[str] = None,
    timeout: float = 60.0,
) -> DiagramPicture:
    """Write a picture of ``diagram`` (any Drake System) next to ``stem``.

    Args:
        diagram: the Diagram (e.g. ``build_scenario(...).diagram``).
        stem: path without suffix, e.g. ``results/ott/diagram_ott_move_3iter``.
        max_depth: nesting depth of the PNG (1: the scenario's systems, the plant
            as one box with its ports).
        full_svg: also write ``<stem>_full.svg`` with every nested level.
        dot_exe: the Graphviz executable (default: ``dot`` on PATH).
    """
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    dot_path = stem.with_suffix(".dot")
    dot_path.write_text(diagram.GetGraphvizString(max_depth=max_depth))
    exe = dot_exe or shutil.which("dot")
    if exe is None:
        return DiagramPicture(
            dot_path,
            note="Graphviz `dot` not found (apt-get install graphviz); wrote the .dot file only",
        )
    png = stem.with_suffix(".png")
    _render(exe, dot_path, png, "png", timeout)
    svg = None
    if full_svg:
        full = stem.parent / f"{stem.name}_full.dot"
        full.write_text(diagram.GetGraphvizString())
        svg = stem.parent / f"{stem.name}_full.svg"
        _render(exe, full, svg, "svg", timeout)
        full.unlink()
    return DiagramPicture(dot_path, png, svg)
