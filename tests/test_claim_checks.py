"""A claim's threshold text and its verdict come from one Check (issue 24)."""

import ast
from pathlib import Path

import pytest

import ej_drake
from ej_drake.papers.claims import (
    Claim,
    above,
    all_of,
    at_least,
    at_most,
    below,
    condition,
    decreasing,
)

PACKAGE = Path(ej_drake.__file__).resolve().parent


@pytest.mark.parametrize(
    "check, text, passed",
    [
        (at_most(1e-6, "1e-6"), "<= 1e-6", True),
        (at_most(1.01e-6, "1e-6"), "<= 1e-6", False),
        (below(1.8e-5, "1.8e-5"), "< 1.8e-5", False),
        (at_least(100.0, "100"), ">= 100", True),
        (above(1.0, "1", what="ID / ID/PB"), "ID / ID/PB > 1", False),
        (at_most(0.2, "0.3", unit=" s"), "<= 0.3 s", True),
        (at_least(0.5, 2 * 0.3, shown="2 x Keppler"), ">= 2 x Keppler", False),
        (at_most(float("nan"), "1"), "<= 1", False),
        (decreasing([3.0, 2.0, 1.0]), "decreasing at each step", True),
        (decreasing([3.0, 3.0]), "decreasing at each step", False),
        (condition("no false alarm", 0 == 0), "no false alarm", True),
        (all_of(at_most(1, "2"), at_most(3, "2", what="b")), "<= 2 and b <= 2", False),
        (
            all_of(at_most(1, "2"), at_most(1, "3", what="b", unit=" m"), aside=True),
            "<= 2 (and b <= 3 m)",
            True,
        ),
        (all_of(at_most(1, "2"), condition("x", True), sep=", "), "<= 2, x", True),
    ],
)
def test_check_text_and_verdict(check, text, passed):
    assert (check.text, check.passed) == (text, passed)


def test_a_computed_limit_needs_its_rule_in_words():
    with pytest.raises(ValueError):
        at_least(1.0, 2.0)


def test_claim_of_takes_threshold_and_holds_from_the_check():
    c = Claim.of("p.x", "p", "s", None, 2.0, "m", at_most(2.0, "1"), note="n")
    assert (c.threshold, c.holds, c.note) == ("<= 1", False, "n")


def test_no_experiment_writes_a_threshold_and_a_verdict_separately():
    """Every Claim in the package is made by Claim.of from a Check: no call passes
    ``threshold`` or ``holds`` itself (Claim(...) with eight or more arguments)."""
    offenders = []
    for path in PACKAGE.rglob("*.py"):
        if path.name == "claims.py":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if not isinstance(node, ast.Call):
                continue
            f = node.func
            name = f.id if isinstance(f, ast.Name) else getattr(f, "attr", "")
            if name != "Claim":
                continue
            kws = {k.arg for k in node.keywords}
            if len(node.args) >= 7 or {"threshold", "holds"} & kws:
                offenders.append(f"{path.relative_to(PACKAGE)}:{node.lineno}")
    assert not offenders, f"Claim(...) with its own threshold/holds: {offenders}"
