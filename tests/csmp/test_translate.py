"""One model in both dialects: the decks/csmp/ twins, and `mimic translate` both ways."""

from pathlib import Path

import numpy as np
import pytest

import mimic
from mimic import ir
from mimic.errors import DeckError
from mimic.cli import main
from mimic.parse.translate import translated_text
from mimic.parse import parse_file

ROOT = Path(__file__).resolve().parents[2]
CSMP = ROOT / "decks" / "csmp"
EXAMPLES = sorted((ROOT / "decks" / "examples").glob("*.deck"))


def states(runs):
    return [(r.t, r.states) for r in runs]


def same_numbers(a, b, tol=0.0):
    assert len(a) == len(b)
    for (ta, ya), (tb, yb) in zip(states(a), states(b)):
        assert np.array_equal(ta, tb)
        assert ya.shape == yb.shape and np.max(np.abs(ya - yb), initial=0.0) <= tol


@pytest.mark.parametrize("stem", ["spring_mass", "lag"])
def test_each_csmp_example_and_its_mimic_twin_give_the_same_numbers(stem):
    csmp = mimic.load(CSMP / f"{stem}.csmp").simulate()
    twin = mimic.load(CSMP / f"{stem}.deck").simulate()
    same_numbers(csmp, twin)
    for a, b in zip(csmp, twin):
        for name in ("X", "V") if stem == "spring_mass" else ("U", "Y"):
            assert np.array_equal(a[name], b[name])


@pytest.mark.parametrize("path", sorted(CSMP.glob("*.csmp")), ids=lambda p: p.stem)
def test_a_csmp_deck_translated_to_mimic_gives_the_same_numbers(path):
    text, _ = translated_text(parse_file(path), "mimic")
    assert "INTGRL" not in text and "END" in text
    same_numbers(mimic.load(path).simulate(), mimic.loads(text, "t.deck", dialect="mimic").simulate())


def _has_events(path):
    return any(isinstance(s, ir.When) for s in parse_file(path).statements)


@pytest.mark.parametrize("path", [p for p in EXAMPLES if _has_events(p)], ids=lambda p: p.stem)
def test_a_mimic_deck_with_when_events_is_untranslatable_to_csmp_not_translated_without_them(path):
    with pytest.raises(DeckError) as caught:
        translated_text(parse_file(path), "csmp")
    assert {d.code for d in caught.value.diagnostics} == {"untranslatable"}
    assert "CSMP III has no form for it" in str(caught.value)


@pytest.mark.parametrize("path", [p for p in EXAMPLES if not _has_events(p)], ids=lambda p: p.stem)
def test_a_mimic_deck_translated_to_csmp_gives_the_same_numbers(path):
    text, notes = translated_text(parse_file(path), "csmp")
    assert text.splitlines()[-3:] == ["END", "STOP", "ENDJOB"]
    translated = mimic.loads(text, "t.csmp").simulate(rtol=1e-8, atol=1e-10)
    # A logical-control INT is written as the integral of a switched derivative: the
    # switch is located as a crossing instead of held, equal to the tolerance.
    same_numbers(mimic.load(path).simulate(rtol=1e-8, atol=1e-10), translated, tol=1e-5)


def test_names_csmp_cannot_spell_are_renamed_and_said_so():
    text, notes = translated_text(parse_file(ROOT / "decks" / "examples" / "coulomb_friction.deck"), "csmp")
    assert "X1DX = INTGRL(0.0, X2DX)" in text
    assert "1DX is written X1DX (not a CSMP name)" in notes


def test_mimic_translate_writes_the_file_and_reports_notes(tmp_path, capsys):
    out = tmp_path / "friction.csmp"
    assert main(["translate", str(ROOT / "decks" / "examples" / "coulomb_friction.deck"), "--to", "csmp", "-o", str(out)]) == 0
    assert "note: 1DX is written X1DX" in capsys.readouterr().err
    assert mimic.load(out).sorted.state_names == ("X1DX", "X", "WF")
    assert main(["translate", str(CSMP / "lag.csmp"), "--to", "mimic"]) == 0
    assert "Y     = INT((U-Y)/TAU, 0.0)" in capsys.readouterr().out


def test_translate_of_a_missing_deck_is_a_usage_error(capsys):
    assert main(["translate", "no/such.csmp", "--to", "mimic"]) == 2
    assert "no such deck file" in capsys.readouterr().err


def test_a_pulse_already_triggered_at_time_zero_keeps_its_first_pulse_in_mimic():
    # CSMP starts a PULSE at TIME = 0 when its trigger is already positive there; MIMIC says so
    # with WHEN(..., START), and the translated deck gives the same numbers.
    text = ("S = INTGRL(0., 6.*COS(6.*TIME))\nY = PULSE(0.05, 0.5 - S)\nON = INTGRL(0., Y)\n"
            "TIMER FINTIM = 0.3, PRDEL = 0.01\nEND\nSTOP\n")
    csmp = mimic.loads(text, "t.csmp").simulate(rtol=1e-9, atol=1e-12)
    translated, _ = translated_text(mimic.loads(text, "t.csmp").deck, "mimic")
    assert ", START) PULSE1 = " in translated
    twin = mimic.loads(translated, "t.deck", dialect="mimic").simulate(rtol=1e-9, atol=1e-12)
    same_numbers(csmp, twin)
    assert twin[0]["ON"][-1] == pytest.approx(0.1, abs=1e-8)
