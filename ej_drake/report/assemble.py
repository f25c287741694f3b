"""The top-level reproduction report: every paper's claims, figures, replays, diagrams.

Each paper's run leaves ``DIR/<paper>/claims.json`` and ``DIR/<paper>/artifacts.json``
(what was written, how long it took, any error, the paper's title, set-up and
summary). :func:`write_report` gathers every paper found there into
``DIR/claims.json`` (all claims) and ``DIR/report.md``, so ``ej-drake reproduce
--paper ott`` refreshes Ott's part and keeps the others (each section says when it
was run).

The report reads top-down in a few minutes: a summary per paper (what holds, what
does not and why), one table of the claims with a short note each, then per paper
its set-up (said once), figures, replays and files. The numbers behind each note
(a claim's ``details`` in ``claims.json``) are footnotes of the paper's own report,
``DIR/<paper>/report.md``. Every link is relative to ``DIR``; the project's
documentation is named as text (the report is read outside the repository).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Iterable, List, Optional, Tuple

from ej_drake.papers.claims import (
    Claim,
    claims_from_json,
    claims_table,
    default_summary,
)

#: Files of a paper's folder the report does not list under "Files" (it shows them
#: otherwise, or they are its own inputs).
_NOT_LISTED = {"claims.json", "artifacts.json", "report.md"}


def _read(out: Path, paper: str) -> Tuple[dict, List[Claim]]:
    folder = out / paper
    art = folder / "artifacts.json"
    info = json.loads(art.read_text()) if art.is_file() else None
    claims_path = folder / "claims.json"
    claims = claims_from_json(claims_path) if claims_path.is_file() else []
    return info, claims


def _mb(n) -> str:
    return f"{n / 1e6:.1f} MB"


def _summary_lines(papers, found) -> List[str]:
    lines = []
    for p in papers:
        info, pc = found[p]
        if info is None:
            lines += [f"**{p}**: not run.", ""]
            continue
        title = info.get("title") or p
        if info.get("error") and not pc:
            lines += [f"**{title}**: the experiment failed (see its section below).", ""]
            continue
        text = info.get("summary") or default_summary(pc)
        lines += [f"**{title}** ({sum(c.holds for c in pc)} of {len(pc)} hold). {text}", ""]
    return lines


def _files(folder: Path, p: str, info: dict) -> List[str]:
    """Links to the paper's other files (log, tables, result JSON)."""
    shown = set(info.get("figures") or [])
    names = sorted(
        f.name
        for f in folder.glob("*")
        if f.is_file() and f.name not in _NOT_LISTED and f.name not in shown
    )
    return [f"[{n}]({p}/{n})" for n in names]


def write_report(
    out: Path,
    papers: Iterable[str],
    extra_sections: Iterable[str] = (),
    earlier: Optional[Path] = None,
) -> List[Claim]:
    """Write ``out/claims.json`` and ``out/report.md`` from the papers' folders;
    return every claim. Papers without results are listed as not run."""
    out = Path(out)
    papers = list(papers)
    where = {p: out if (out / p).is_dir() or earlier is None else Path(earlier) for p in papers}
    found = {p: _read(where[p], p) for p in papers}
    claims = [c for p in papers for c in found[p][1]]
    (out / "claims.json").write_text(json.dumps([c.to_dict() for c in claims], indent=2))

    held = sum(c.holds for c in claims)
    lines = [
        "# ej-drake reproduction report",
        "",
        f"{held} of {len(claims)} claims hold. Written by `ej-drake reproduce`: every claim's "
        "scenario and threshold were fixed before its result was seen, and a claim that does "
        "not hold is reported with its reason, never re-tuned (the claims format: see "
        "docs/claims.md in the repository).",
        "",
        "## Summary",
        "",
    ]
    lines += _summary_lines(papers, found)
    lines += [
        "| paper | claims | hold | run at | wall time | status |",
        "|---|---|---|---|---|---|",
    ]
    for p in papers:
        info, pc = found[p]
        if info is None:
            lines.append(f"| {p} | - | - | - | - | not run |")
            continue
        status = "error (see below)" if info.get("error") else "ran"
        lines.append(
            f"| {p} | {len(pc)} | {sum(c.holds for c in pc)} | {info['started']} | "
            f"{info['wall_s']:.0f} s | {status} |"
        )
    reports = ", ".join(
        f"[{p}/report.md]({p}/report.md)" for p in papers if (where[p] / p / "report.md").is_file()
    )
    lines += [
        "",
        "## Claims",
        "",
        "The note says how our run differs from the paper's, or why a claim fails. The "
        "numbers behind each note are the footnotes of the paper's own report"
        + (f" ({reports})" if reports else "")
        + " and the `details` in `claims.json`.",
        "",
    ]
    lines += claims_table(claims, footnotes=False)

    for p in papers:
        info, _ = found[p]
        if info is None:
            continue
        lines += ["", f"## {p}", ""]
        if info.get("model"):
            lines += [f"Set-up: {info['model']}", ""]
        lines.append(
            f"Experiment {info['experiment_s']:.0f} s, replays and diagrams "
            f"{info['wall_s'] - info['experiment_s']:.0f} s (wall time on this machine)."
        )
        if info.get("error"):
            lines += ["", "**Error:**", "", "```", info["error"].rstrip(), "```"]
        if info.get("figures"):
            lines += ["", "Figures (matplotlib, mirroring the paper's):", ""]
            lines += [f"![{Path(f).stem}]({p}/{f})" for f in info["figures"]]
        files = _files(where[p] / p, p, info)
        if files:
            lines += ["", "Files: " + ", ".join(files) + "."]
        if info.get("replays"):
            lines += [
                "",
                "Replays (Meshcat, self-contained HTML; open in a browser) and "
                "diagrams (Graphviz from Drake):",
                "",
                "| replay | scenario | shows | simulated | size | diagram |",
                "|---|---|---|---|---|---|",
            ]
            for r in info["replays"]:
                shows = r["caption"]
                if r["exaggerate"] != 1.0:
                    shows += (
                        f" ({', '.join(r['exaggerated_joints'])} drawn x{r['exaggerate']:g}"
                        "; physics unchanged)"
                    )
                diagram = (
                    f"[png]({p}/{r['diagram_png']})"
                    if r["diagram_png"]
                    else (f"[dot]({p}/{r['diagram_dot']}) {r['diagram_note']}")
                )
                if r.get("diagram_svg"):
                    diagram += f", [full svg]({p}/{r['diagram_svg']})"
                lines.append(
                    f"| [{r['name']}]({p}/{r['replay']}) | `{r['scenario']}` | {shows} | "
                    f"{r['simulated_s']:.1f} s | {_mb(r['replay_bytes'])} | {diagram} |"
                )
    for section in extra_sections:
        lines += [""] + section.rstrip().splitlines()
    (out / "report.md").write_text("\n".join(lines) + "\n")
    return claims
