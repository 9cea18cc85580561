"""Parameter constancy (mimic.fit.constancy) and the out-of-library control it serves.

The control of the validation protocol (CLOSING-THE-LOOP.md, sec. 6): an effect the library
cannot express must be answered "unexplained", not "explained" by a steady effect that
soaks up part of it. Here a knock (a short force pulse on the second mass at T = 0.55 s)
rings the drive train; a drive variation near the ringing frequency, a friction force and
a hysteresis all pass the information criterion and the held-out blocks, but each is
nearly zero in the record's first half and large in its second.
"""

import numpy as np
import pytest

import mimic
from mimic.fit.constancy import constancy, halves
from mimic.fit.data import Record
from mimic.fit.loop import Options, fit, noise_scales
from mimic.fit.report import to_json
from mimic.fit.solve import Problem
from mimic.fit.synth import sample_times

KNOCK = "         FK       0.6*EXP(-((T-0.55)/0.01)**2)"


def test_halves_split_the_fit_samples_at_their_median():
    mask = np.ones(11, dtype=bool)
    mask[[3, 8]] = False
    first, second = halves(mask)
    assert first.sum() == 4 and second.sum() == 5
    assert not (first & second).any() and ((first | second) == mask).all()
    assert np.flatnonzero(first).max() < np.flatnonzero(second).min()


def _record(model, t, noise=1e-4, seed=3):
    run = model.simulate(times=t, rtol=1e-9, atol=1e-12)[0]
    rng = np.random.default_rng(seed)
    return Record("m.csv", t, {c: run[c] + rng.normal(0, noise, t.size) for c in ("X1", "X2")})


def _problem(model, record):
    mask = np.ones(record.n_samples, dtype=bool)
    return Problem(model, record.t, record.channels, noise_scales(record), mask, {}, 1e-8, 1e-11)


def test_a_parameter_the_record_really_has_is_steady_and_one_that_changes_halfway_is_not(models):
    plain = models("drivetrain.deck")
    t = sample_times(1.0, 300)
    lines = "\n".join(plain.deck.lines)
    # the record's second mass is 20 % heavier throughout: M2 is steady
    heavy = mimic.loads(lines.replace(".02       100.", ".024      100."))
    problem = _problem(plain, _record(heavy, t))
    verdict = constancy(problem, ["M2"], {"M2": 0.024}, problem.simulate([{"M2": 0.024}])[0], {"M2": (1e-4, 1.0)}, {"M2": 1e-5})
    assert verdict.tested and verdict.steady
    # ... whereas a ground spring 40 % stiffer from T = 0.5 s on is no one stiffness
    stiffer = mimic.loads(lines.replace("F3       K3*X2", "F3       K3*X2*FSW(T-0.5,1.,1.,1.4)"))
    problem = _problem(plain, _record(stiffer, t))
    verdict = constancy(problem, ["K3"], {"K3": 60.0}, problem.simulate([{"K3": 60.0}])[0], {"K3": (1.0, 1e4)}, {"K3": 0.05})
    assert verdict.tested and not verdict.steady and verdict.name == "K3"
    # (each half is simulated from T = 0 with one stiffness: the second half's value is a compromise)
    assert verdict.first == pytest.approx(50.0, rel=0.05) and verdict.second > 1.1 * verdict.first
    assert "differ between the record's halves" in verdict.note()


def test_a_knock_outside_the_library_is_reported_unexplained_not_explained(models):
    plain = models("drivetrain.deck")
    text = "\n".join(plain.deck.lines).replace("         2DX2     (F2-F3)/M2", "         2DX2     (F2-F3+FK)/M2\n" + KNOCK)
    record = _record(mimic.loads(text), sample_times(1.0, 400))
    report = to_json(fit(plain, record, options=Options(max_effects=1)))
    assert report["effects"] == []
    assert report["unexplained"]
    assert report["evidence"][0].startswith(("no missing effect found", "the residual stays unexplained"))
    halves_notes = [c for c in report["candidates"] if "differ between the record's halves" in c["note"]]
    assert halves_notes, [(c["kind"], c["note"]) for c in report["candidates"] if c["fitted"]]
    for c in report["channels"]:
        assert report["after"]["rms"][c] == pytest.approx(report["before"]["rms"][c])


def test_halves_that_agree_to_a_few_per_cent_are_steady_whatever_their_standard_errors(models):
    """A fit's residual is correlated beyond what the effective sample size captures: on a
    quiet record a stiffness 2 % higher in the second half stands many standard errors apart,
    yet it is one stiffness for any purpose; the relative tolerance (20 % of the size) keeps
    the rule from refusing a true effect (the issue's friction refused at 2.996 against 3.052)."""
    plain = models("drivetrain.deck")
    lines = "\n".join(plain.deck.lines)
    drift = mimic.loads(lines.replace("F3       K3*X2", "F3       K3*X2*FSW(T-0.5,1.,1.,1.02)"))
    problem = _problem(plain, _record(drift, sample_times(1.0, 300), noise=1e-6))
    values = {"K3": 50.5}
    out = problem.simulate([values])[0]
    strict = constancy(problem, ["K3"], values, out, {"K3": (1.0, 1e4)}, {"K3": 0.05})
    assert strict.tested and not strict.steady and strict.sigmas > 4
    relative = constancy(problem, ["K3"], values, out, {"K3": (1.0, 1e4)}, {"K3": 0.05}, scale={"K3": 50.5})
    assert relative.steady
