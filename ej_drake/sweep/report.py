"""The report section of a sweep (``DIR/section.md``) and gathering sections.

:func:`write_section` writes what was run (command, size, cluster, wall time),
per case the point counts and each metric's min / median / max, where the
figures' thresholds are crossed, the distinct reasons of failed and diverged
points, the figures and links to the tables. :func:`sweep_sections` finds the
sections of every sweep folder below a results folder and rebases their links,
for ``ej-drake reproduce``'s ``report.md``.
"""

import math
import re
from collections import Counter
from pathlib import Path
from typing import List

import numpy as np

from ej_drake.sweep.metrics import METRICS, columns
from ej_drake.sweep.store import CSV, MANIFEST, PARQUET

SECTION = "section.md"


def _fmt(x) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    if isinstance(x, float) and math.isinf(x):
        return "inf"
    return f"{x:.3g}"


def _command(loaded) -> str:
    from ej_drake.sweep.load import sweep_files

    shipped = {p.resolve() for p in sweep_files()}
    name = f"diagrams/sweeps/{loaded.path.name}" if loaded.path in shipped else str(loaded.path)
    return f"ej-drake sweep {name}" + (" --full" if loaded.full else "")


def _draws(loaded) -> int:
    s = loaded.spec.sample
    return s.full_count if (loaded.full and s.full_count) else s.count


def _stats(values) -> str:
    vals = np.array([v for v in values if v is not None and not math.isnan(v)], float)
    if not vals.size:
        return "-"
    return f"{_fmt(float(vals.min()))} / {_fmt(float(np.median(vals)))} / {_fmt(float(vals.max()))}"


def _axes_text(loaded) -> str:
    parts = []
    for a in loaded.spec.axes:
        vals = sorted({p.values[a.path] for p in loaded.points() if a.path in p.values})
        unit = f" {a.unit}" if a.unit else ""
        if len(vals) <= 6:
            parts.append(f"`{a.path}` in {{{', '.join(f'{v:.3g}' for v in vals)}}}{unit}")
        else:
            parts.append(f"`{a.path}` {len(vals)} values {vals[0]:.3g} .. {vals[-1]:.3g}{unit}")
    return "; ".join(parts) or "no axes"


def write_section(loaded, table, out: Path, figures: List[dict], runs: List[dict]) -> str:
    """Write ``out/section.md`` and return its text (module docstring)."""
    rows = table.to_pylist()
    spec = loaded.spec
    cases = [c.label for c in spec.cases] or [""]
    last = runs[-1] if runs else {}
    mc = spec.sample is not None
    size = ("full" if loaded.full else "default") + " size"
    lines = [f"## Sweep: {loaded.title}", ""]
    if spec.description:
        lines += [" ".join(spec.description.split()), ""]
    worker_s = sum(
        r.get("wall_time") or 0.0
        for r in rows
        if isinstance(r.get("wall_time"), float) and math.isfinite(r["wall_time"])
    )
    lines += [
        f"`{_command(loaded)}` ({size}): base scenario `{spec.base}`, "
        + (f"{len(cases)} case(s) x " if spec.cases else "")
        + (f"{_draws(loaded)} Monte Carlo draws (seed {spec.sample.seed}) of " if mc else "")
        + f"{_axes_text(loaded)}: {len(loaded.points())} points, {len(rows)} in the table. "
        f"Last run: {last.get('computed', 0)} computed, {last.get('reused', 0)} reused "
        f"from earlier runs, on {last.get('cluster', '?')}, {last.get('wall_s', 0.0):.0f} s "
        f"wall; the points took {worker_s:.0f} s of worker time in all (wall times on the "
        "machine that ran them).",
        "",
    ]
    metrics = columns(loaded.plan)
    numeric = [m for m in metrics if METRICS[m].kind == "float"]
    head = ["case", "points", "ok", "diverged", "failed"] + [
        f"{m} ({METRICS[m].unit})" if METRICS[m].unit else m for m in numeric
    ]
    lines += [
        "Per case: point counts, and each metric's min / median / max over the "
        "points that have a value.",
        "",
        "| " + " | ".join(head) + " |",
        "|" + "---|" * len(head),
    ]
    for c in cases:
        sub = [r for r in rows if r["case"] == c]
        counts = Counter(r["status"] for r in sub)
        cells = [
            c or "(base)",
            str(len(sub)),
            str(counts["ok"]),
            str(counts["diverged"]),
            str(counts["failed"]),
        ] + [_stats([r.get(m) for r in sub]) for m in numeric]
        lines.append("| " + " | ".join(x.replace("|", "\\|") for x in cells) + " |")
    bounds = []
    for k, f in enumerate(figures, 1):
        if f.get("threshold") is None:
            continue
        if "boundary" in f:
            what = ", ".join(f"{c or '(base)'} {a} of {n}" for c, (a, n) in f["boundary"].items())
            bounds.append(
                f"- Figure {k} ({f['metric']} > {f['threshold']:g}, "
                f"{'points' if mc else 'cells'} above the line): {what or 'no data'}."
            )
        if "crossings" in f:
            what = ", ".join(
                f"{c}: {'none' if x is None else f'{x:.3g}'}" for c, x in f["crossings"].items()
            )
            bounds.append(
                f"- Figure {k} (where {f['metric']} crosses {f['threshold']:g}): "
                f"{what or 'no data'}."
            )
    if bounds:
        lines += ["", "Boundaries (thresholds fixed in the sweep file before the run):", ""]
        lines += bounds
    base = str(loaded.base_path)
    bad = Counter(
        (
            r["case"],
            r["status"],
            _short((r.get("error") or "").replace(base, loaded.base_path.name)),
        )
        for r in rows
        if r["status"] != "ok"
    )
    if bad:
        lines += [
            "",
            "Points that did not run to a normal end (status, reason; "
            "the table has every reason in full):",
            "",
        ]
        for (c, status, why), n in bad.most_common(8):
            lines.append(f"- {n} x {status}{f' ({c})' if c else ''}: {why}")
        if len(bad) > 8:
            lines.append(f"- ... and {len(bad) - 8} other reasons")
    for k, f in enumerate(figures, 1):
        lines += ["", f"![Figure {k}]({f['file']})", "", f"*Figure {k}: {f['caption']}.*"]
    lines += [
        "",
        f"Table: [{PARQUET}]({PARQUET}), [{CSV}]({CSV}) (one row per point: axis "
        "values, metrics, status, error, simulated and wall time, worker).",
    ]
    text = "\n".join(lines) + "\n"
    (Path(out) / SECTION).write_text(text)
    return text


def _short(text: str, n: int = 160) -> str:
    text = re.sub(r"\s+", " ", text)
    text = re.sub(r"\d+\.\d+", "#", text)  # group reasons that differ in numbers only
    return text if len(text) <= n else text[: n - 3] + "..."


_LINK = re.compile(r"\]\((?!https?://|/|#)([^)]+)\)")


def sweep_sections(root: Path) -> List[str]:
    """The section.md of every sweep folder under ``root`` (sorted), with its
    relative links rewritten relative to ``root``."""
    root = Path(root)
    out = []
    for section in sorted(root.rglob(SECTION)):
        if not (section.parent / MANIFEST).is_file():
            continue
        rel = section.parent.relative_to(root).as_posix()
        if (section.parent / "FAILED").is_file():  # interrupted: its section may be old
            out.append(
                f"## Sweep in {rel}\n\nUnfinished ([FAILED]({rel}/FAILED) says why): run "
                "its `ej-drake sweep` command again to resume it."
            )
            continue
        text = section.read_text()
        out.append(_LINK.sub(lambda m, rel=rel: f"]({rel}/{m.group(1)})", text))
    return out
