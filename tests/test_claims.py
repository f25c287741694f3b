"""The papers' claims as reproduced: every claim that holds today must keep holding,
every claim that does not is a strict xfail with its reason, so a change in either
direction fails the suite. Each paper's experiment runs once (a session fixture; each
paper is an xdist group of its own, so the three spread over the workers) and writes
its figures.

Full length: the whole module is ``slow`` (``pytest -m slow``, run by .ci/run after
the fast suite, and ``ej-drake reproduce``). The fast suite runs every claim's
scenario shortened, with thresholds of its own: tests/test_claims_short.py."""

import math
import re

import numpy as np
import pytest

pytestmark = pytest.mark.slow

#: Claims that hold (paper -> ids).
HOLD = {
    "ott": [
        "ott.position_accuracy",
        "ott.reference_error",
        "ott.stiffness",
        "ott.iterations",
        "ott.estimate_tracks_base",
        "ott.passivity",
        "ott.asymptotic_stability",
    ],
    "keppler": [
        "keppler.desired_dynamics",
        "keppler.torque_limit",
        "keppler.lyapunov",
        "keppler.impact_settling",
        "keppler.impact_vs_pd",
        "keppler.rigid_limit",
        "keppler.passivity_observer",
        "keppler.collision_detected",
    ],
    "giusti": [
        "giusti.exact_convergence",
        "giusti.fast_fwd_best",
        "giusti.payload_bounded",
        "giusti.id_vs_idpb_mismatch",
        "giusti.sawing_pd_degrades",
        "giusti.friction_id",
        "giusti.control_time",
    ],
}
#: Claims that do not hold, with the reason (the claim's note says more).
FAIL = {
    "keppler.passivity": "the controller's model-based qdd, q3 (footnote 6) lack tau_ext, "
    "so its storage is not the passive one along a run with tau_ext",
    "giusti.sawing_fwd_robust": "fwd-ID/PB's peak-to-peak reaches 0.53 of PDFC's in the "
    "first phase (the claim asks <= 0.5)",
}
FIGURES = {
    "ott": [f"fig{k}_" for k in range(4, 10)] + ["passivity"],
    "keppler": [
        "keppler_fig4_tracking",
        "keppler_fig5_impact",
        "keppler_observer_gain",
        "keppler_observer_impact",
    ],
    "giusti": ["giusti_fig4_fast", "giusti_fig5_payload", "giusti_fig6_sawing", "giusti_readings"],
}


def _run(paper, out):
    if paper == "ott":
        from ej_drake.papers.ott.experiment import run_ott

        return run_ott(out, progress=False)
    if paper == "keppler":
        from ej_drake.papers.keppler.experiment import run_keppler

        return run_keppler(out)
    from ej_drake.papers.giusti.experiment import run_giusti

    return run_giusti(out)


@pytest.fixture(scope="session")
def paper_runs(tmp_path_factory):
    """paper -> (output folder, {id: Claim}): each paper's experiment, run once."""
    cache = {}

    def get(paper):
        if paper not in cache:
            out = tmp_path_factory.mktemp(paper)
            cache[paper] = out, {c.id: c for c in _run(paper, out)}
        return cache[paper]

    return get


def _group(paper):
    """Each paper's tests in one xdist group (``--dist loadgroup``, tests/conftest.py):
    its experiment runs once, on one worker, and the three papers share two workers."""
    return pytest.mark.xdist_group(f"claims_{paper}")


def _papers():
    return [pytest.param(paper, marks=_group(paper)) for paper in sorted(HOLD)]


def _claim_cases():
    cases = []
    for paper, ids in HOLD.items():
        cases += [pytest.param(paper, cid, id=cid, marks=_group(paper)) for cid in ids]
    for cid, reason in FAIL.items():
        cases.append(
            pytest.param(
                cid.split(".")[0],
                cid,
                id=cid,
                marks=[pytest.mark.xfail(strict=True, reason=reason), _group(cid.split(".")[0])],
            )
        )
    return sorted(cases, key=lambda c: c.values[0])  # one paper's claims together


@pytest.mark.timeout(900)
@pytest.mark.parametrize("paper,claim_id", _claim_cases())
def test_claim(paper_runs, paper, claim_id):
    _, claims = paper_runs(paper)
    assert claim_id in claims, f"{claim_id} not computed; claims: {sorted(claims)}"
    c = claims[claim_id]
    assert c.measured is not None and math.isfinite(c.measured), c
    assert c.note, f"{claim_id} has no note"
    assert c.holds, f"{claim_id} does not hold: {c.measured} {c.unit} ({c.threshold}); {c.note}"


@pytest.mark.timeout(900)
@pytest.mark.parametrize("paper", _papers())
def test_every_claim_is_guarded_and_figures_written(paper_runs, paper):
    out, claims = paper_runs(paper)
    guarded = set(HOLD[paper]) | {cid for cid in FAIL if cid.startswith(paper + ".")}
    assert set(claims) == guarded, f"claims not in HOLD/FAIL: {set(claims) ^ guarded}"
    pngs = [p.name for p in out.glob("*.png")]
    for stem in FIGURES[paper]:
        hits = [p for p in pngs if p.startswith(stem)]
        assert hits, f"{paper}: figure {stem}* missing ({pngs})"
        assert all((out / p).stat().st_size > 10_000 for p in hits), hits
    assert all(np.isfinite(c.measured) for c in claims.values())


#: A note is read in the report's table: one or two sentences.
NOTE_WORDS = 60
HISTORY = re.compile(r"first version|earlier (choice|version)|was fixed|; fixed\b", re.I)


@pytest.mark.timeout(900)
@pytest.mark.parametrize("paper", _papers())
def test_notes_are_short_and_the_summary_says_what_fails(paper_runs, paper):
    """Every note fits the report's table (the numbers behind it are its details),
    none tells development history, and the paper's summary (three sentences or so)
    names every claim that does not hold."""
    _, claims = paper_runs(paper)
    for c in claims.values():
        assert len(c.note.split()) <= NOTE_WORDS, f"{c.id}: {len(c.note.split())} words"
        assert not HISTORY.search(c.note + c.details), f"{c.id}: history in {c.note}"
        assert "MODEL_DATA" not in c.note + c.details and "DESIGN" not in c.note + c.details
    from ej_drake.report.reproduce import PAPERS

    spec = PAPERS[paper]
    text = spec.summary_of(list(claims.values()))
    sentences = len(re.findall(r"[.!?]\)?(?:\s+|$)", text.strip()))
    assert 1 <= sentences <= 4, f"{paper} summary has {sentences} sentences: {text}"
    for c in claims.values():
        assert (c.id in text) == (not c.holds), f"{c.id} ({c.holds}) in the summary: {text}"
    assert spec.model and spec.title
