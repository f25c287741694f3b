"""Claims: a paper's statement, the paper's number, ours, and whether it holds.

Every paper experiment returns a list of :class:`Claim`. ``ej-drake reproduce``
writes them to ``claims.json`` and a table in ``report.md``. A claim that does
not hold is reported as not holding, with the reason in ``note``; its threshold
and scenario are fixed before results are seen (see docs/claims.md in the
repository).

``note`` is what a reviewer reads in the report's table: one or two sentences (how
our set-up differs, or why the claim fails). ``details`` holds the numbers behind
it (per-joint values, the other gains, wall times); it is kept in ``claims.json``
and printed as a footnote of the report.
"""

import dataclasses
import json
import math
from pathlib import Path
from typing import Iterable, List, Optional


@dataclasses.dataclass(frozen=True)
class Check:
    """A claim's test, written once: ``text`` is what the report shows as the
    threshold, ``passed`` whether the measured value passes it. Made by
    :func:`at_most`, :func:`below`, :func:`at_least`, :func:`above`,
    :func:`decreasing`, :func:`condition` and :func:`all_of`, each from the value and
    one limit, so the text and the test cannot disagree."""

    text: str
    passed: bool


def _compare(value, op: str, limit, what: str, unit: str, shown: Optional[str]) -> Check:
    """``value op limit``. A ``limit`` given as text is shown as written; a number
    computed from the run (``2 * s_keppler``) needs ``shown``, the rule in words."""
    if isinstance(limit, str):
        bound, shown = float(limit), limit if shown is None else shown
    elif shown is None:
        raise ValueError("a computed limit needs `shown`, the rule in words")
    else:
        bound = float(limit)
    passed = {
        "<=": value <= bound,
        "<": value < bound,
        ">=": value >= bound,
        ">": value > bound,
    }[op]
    head = f"{what} " if what else ""
    return Check(f"{head}{op} {shown}{unit}", bool(passed))


def at_most(value, limit, what: str = "", unit: str = "", shown: Optional[str] = None) -> Check:
    """``value <= limit`` (text ``[what ]<= limit[unit]``)."""
    return _compare(value, "<=", limit, what, unit, shown)


def below(value, limit, what: str = "", unit: str = "", shown: Optional[str] = None) -> Check:
    """``value < limit``."""
    return _compare(value, "<", limit, what, unit, shown)


def at_least(value, limit, what: str = "", unit: str = "", shown: Optional[str] = None) -> Check:
    """``value >= limit``."""
    return _compare(value, ">=", limit, what, unit, shown)


def above(value, limit, what: str = "", unit: str = "", shown: Optional[str] = None) -> Check:
    """``value > limit``."""
    return _compare(value, ">", limit, what, unit, shown)


def decreasing(values) -> Check:
    """Every value below the one before it."""
    values = list(values)
    return Check("decreasing at each step", all(b < a for a, b in zip(values, values[1:])))


def condition(text: str, passed) -> Check:
    """A test that is not a bound on one number (an ordering, "no false alarm"),
    stated once as ``text`` beside the expression that decides it."""
    return Check(text, bool(passed))


def all_of(first: Check, *more: Check, sep: str = " and ", aside: bool = False) -> Check:
    """Every check passes; text ``first<sep>more...`` or, with ``aside``,
    ``first (and more...)``."""
    rest = sep.join(c.text for c in more)
    text = (
        f"{first.text} (and {rest})" if aside else sep.join([first.text] + [c.text for c in more])
    )
    return Check(text, first.passed and all(c.passed for c in more))


@dataclasses.dataclass
class Claim:
    """One reproduced statement of a paper. Experiments make it with
    :meth:`Claim.of` from a :class:`Check`, which gives both ``threshold`` and
    ``holds``."""

    id: str  # e.g. "ott.position_accuracy"
    paper: str  # "keppler" | "ott" | "giusti"
    statement: str  # what is claimed, in one sentence
    paper_value: Optional[str]  # the paper's number as text ("< 1.8e-5 m"), or None
    measured: Optional[float]  # our number (None: could not be measured; see note)
    unit: str  # unit of measured and threshold
    threshold: Optional[str]  # the test applied to measured, e.g. "<= 1.8e-5"
    holds: bool  # whether measured passes the threshold
    note: str = ""  # one or two sentences: how ours differs, why it fails
    details: str = ""  # the numbers behind the note (claims.json, report footnote)

    @classmethod
    def of(
        cls,
        id: str,
        paper: str,
        statement: str,
        paper_value: Optional[str],
        measured: Optional[float],
        unit: str,
        check: Check,
        note: str = "",
        details: str = "",
    ) -> "Claim":
        """The claim whose threshold and verdict are ``check``'s."""
        return cls(
            id,
            paper,
            statement,
            paper_value,
            measured,
            unit,
            check.text,
            check.passed,
            note,
            details,
        )

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        if isinstance(d["measured"], float) and not math.isfinite(d["measured"]):
            d["measured"] = str(d["measured"])
        return d


def write_claims(claims: Iterable[Claim], out: Path, summary: str = "", model: str = "") -> None:
    """Write ``claims.json`` and ``report.md`` (the paper's summary and set-up, a
    table of every claim, the details as footnotes) into out."""
    claims: List[Claim] = list(claims)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "claims.json").write_text(json.dumps([c.to_dict() for c in claims], indent=2))
    (out / "report.md").write_text(report_markdown(claims, summary=summary, model=model))


def _fmt(x) -> str:
    if x is None:
        return "n/a"
    if isinstance(x, float):
        return f"{x:.4g}"
    return str(x)


def report_markdown(
    claims: List[Claim],
    title: str = "ej-drake reproduction report",
    summary: str = "",
    model: str = "",
) -> str:
    """The claims as Markdown: title, summary, set-up, the table (id, statement,
    paper, ours, threshold, holds, note) and the details as footnotes."""
    held = sum(c.holds for c in claims)
    lines = [f"# {title}", "", f"{held} of {len(claims)} claims hold.", ""]
    if summary:
        lines += [summary, ""]
    if model:
        lines += [f"Set-up: {model}", ""]
    lines += claims_table(claims)
    details = claims_footnotes(claims)
    if details:
        lines += ["", "## Details", ""] + details
    return "\n".join(lines) + "\n"


def _cell(s: str) -> str:
    return s.replace("|", "\\|").replace("\n", " ")


def _footnote_label(c: Claim) -> str:
    """A footnote label from the claim's id ("keppler.passivity" -> "keppler-passivity")."""
    return "".join(ch if ch.isalnum() else "-" for ch in c.id)


def claims_table(claims: List[Claim], footnotes: bool = True) -> List[str]:
    """The Markdown table rows of the claims (header included); with ``footnotes``
    a claim with details gets a footnote reference after its note
    (:func:`claims_footnotes`)."""
    lines = [
        "| id | statement | paper value | ours | unit | threshold | holds | note |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for c in claims:
        note = c.note + (f" [^{_footnote_label(c)}]" if c.details and footnotes else "")
        cells = [
            c.id,
            c.statement,
            _fmt(c.paper_value),
            _fmt(c.measured),
            c.unit,
            _fmt(c.threshold),
            "yes" if c.holds else "**no**",
            note,
        ]
        lines.append("| " + " | ".join(_cell(s) for s in cells) + " |")
    return lines


def claims_footnotes(claims: List[Claim]) -> List[str]:
    """Markdown footnotes with every claim's details (referenced by :func:`claims_table`)."""
    return [
        f"[^{_footnote_label(c)}]: {c.id}: {' '.join(c.details.split())}"
        for c in claims
        if c.details
    ]


def claims_from_json(path: Path) -> List[Claim]:
    """Read a ``claims.json`` written by :func:`write_claims` back into Claims."""
    out = []
    for d in json.loads(Path(path).read_text()):
        if isinstance(d.get("measured"), str):  # "inf" / "nan" written as text
            d["measured"] = float(d["measured"])
        out.append(Claim(**d))
    return out


def join_and(items: Iterable[str]) -> str:
    """ "a", "a and b", "a, b and c"."""
    items = [s for s in items if s]
    if len(items) <= 1:
        return "".join(items)
    return ", ".join(items[:-1]) + " and " + items[-1]


def held_sentence(claims: List[Claim], lead: str, phrases: dict) -> str:
    """``lead`` + "k of n claims hold: " + the phrase of every claim that holds
    (``phrases[id]``, a function of the claim; claims without a phrase are named by
    their id), as one sentence."""
    held = [c for c in claims if c.holds]
    what = join_and(phrases[c.id](c) if c.id in phrases else c.id for c in held)
    head = f"{lead}{len(held)} of {len(claims)} claims hold"
    return f"{head}: {what}." if held else f"{head}."


def _lower_first(s: str) -> str:
    """The sentence with its first word in lower case if that word is an ordinary
    capitalised word ("The ..." -> "the ...", "ID/PB" and "K_P" stay)."""
    word = s.split(" ", 1)[0]
    return s[:1].lower() + s[1:] if word[:1].isupper() and word[1:].islower() else s


def failed_sentences(claims: List[Claim], names: Optional[dict] = None) -> str:
    """One sentence per claim that does not hold: its name (``names[id]``, else the
    id) and its note (the reason)."""
    names = names or {}
    out = []
    for c in claims:
        if c.holds:
            continue
        name = f"{names[c.id]} ({c.id})" if c.id in names else c.id
        out.append(f"{name} does not hold: {_lower_first(c.note.strip()).rstrip('.')}.")
    return " ".join(out)


def default_summary(claims: List[Claim]) -> str:
    """A paper's summary for a module without a ``summary`` hook: what holds, what
    does not and why (the failing claims' notes)."""
    return " ".join(s for s in (held_sentence(claims, "", {}), failed_sentences(claims)) if s)
