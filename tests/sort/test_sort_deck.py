"""sort_deck on the thesis decks and on small decks: order, levels, states, checks."""

from pathlib import Path

import pytest

from mimic import ir
from mimic.errors import DeckError
from mimic.parse import parse_deck, parse_file
from mimic.parse.unparse import expr_text
from mimic.sort import describe, sort_deck, statement_reads

ROOT = Path(__file__).resolve().parents[2]
THESIS = ["polynomial", "cycloidal", "surface_error"]
EXAMPLES = sorted((ROOT / "decks" / "examples").glob("*.deck"))


def sort_text(text: str, strict: bool = False) -> ir.SortedModel:
    return sort_deck(parse_deck(text), strict=strict)


def errors_of(text: str, strict: bool = False) -> list:
    with pytest.raises(DeckError) as info:
        sort_text(text, strict)
    return info.value.errors


@pytest.fixture(scope="module", params=THESIS)
def thesis(request):
    return sort_deck(parse_file(ROOT / "decks" / f"{request.param}.deck"))


def test_every_statement_comes_after_what_it_reads(thesis):
    position = {a.target: i for i, a in enumerate(thesis.order)}
    for i, a in enumerate(thesis.order):
        for name in statement_reads(a):
            assert position.get(name, -1) < i, (a.target, name)


def test_thesis_states_are_the_six_integrators_in_deck_order(thesis):
    assert thesis.state_names == ("1DXC", "XC", "1DXP", "XP", "1DXD", "XD")
    xd = thesis.states[-1]
    assert (xd.derivative, xd.initial) == (ir.Name("1DXD", xd.derivative.loc), ir.Name("SP3", xd.initial.loc))


def test_thesis_levels(thesis):
    level = {name: k for k, names in enumerate(thesis.levels) for name in names}
    assert {"T", "KMC", "TR", "XC", "XD"} <= set(thesis.levels[0])
    # The chain that carries the cam into the lens: DCF (FSW of FSW) -> F4 -> FD3 -> 2DXC.
    assert level["DCT"] < level["DCF"] < level["FD4"] < level["F4"] < level["FD3"] < level["2DXC"]
    assert level["2DXC"] == len(thesis.levels) - 1
    assert level["SP3"] == 1 and level["FD6"] == 2


def test_thesis_warnings_are_exactly_dcc_and_nnn(thesis):
    assert sorted((w.code, w.message.split()[0]) for w in thesis.warnings) == [
        ("unused-variable", "DCC"),
        ("unused-variable", "NNN"),
    ]


def test_thesis_switches_are_the_six_fsw_calls_on_four_crossings(thesis):
    assert [s.func for s in thesis.switches] == ["FSW"] * 6
    assert [s.statement.target for s in thesis.switches] == ["VCT", "VCF", "DCT", "DCF", "F4", "FD6"]
    for s in thesis.switches:
        assert s.site is s.statement.expr  # the Call node itself, found by identity
        assert expr_text(s.crossings[0].expr) == expr_text(s.site.args[0])
        assert s.can_slide and not s.crossings[0].time_only
    # VCT/DCT both switch on SC2 and VCF/DCF on SC: one crossing each, the same object.
    assert [s.crossings[0].index for s in thesis.switches] == [0, 1, 0, 1, 2, 3]
    vct, vcf, dct, dcf = thesis.switches[:4]
    assert dct.crossings[0] is vct.crossings[0] and dcf.crossings[0] is vcf.crossings[0]
    assert vct.crossings[0].expr is vct.site.args[0]  # the first FSW's argument stands for both
    assert [c.index for c in thesis.crossings] == list(range(4))


def test_fsw_crossings_are_shared_by_text_never_through_memory():
    model = sort_deck(parse_deck("""
    X = INT(-X, 1.0)
    A = FSW(X-0.5, 1.0, 2.0, 3.0)
    B = FSW(X - 0.5, 4.0, 5.0, 6.0)
    C = FSW(X-0.25, 1.0, 2.0, 3.0)
    D = FSW(DLY(X, 0.1)-0.5, 1.0, 2.0, 3.0)
    E = FSW(DLY(X, 0.1)-0.5, 1.0, 2.0, 3.0)
    FIN(T, 1.0)
    END
    """))
    index = {s.statement.target: s.crossings[0].index for s in model.switches}
    assert index["A"] == index["B"]  # spacing is not part of the expression
    assert len({index["A"], index["C"], index["D"], index["E"]}) == 4
    assert len(model.crossings) == 4


def test_thesis_initial_values_from_describe(thesis):
    summary = describe(thesis)
    initial = {s["name"]: s["initial_values"] for s in summary["states"]}
    # Appendix C: SV1 = SV2 = SV3 = 5 in/s, SP1 = SP2 = 0, SP3 = H = 6 in; four runs.
    assert initial == {"1DXC": [5.0] * 4, "XC": [0.0] * 4, "1DXP": [5.0] * 4, "XP": [0.0] * 4, "1DXD": [5.0] * 4, "XD": [6.0] * 4}
    assert summary["title"] == "CAM DESIGN MODEL"
    assert [p["KMC"] for p in summary["parameter_sets"]] == [2000.0, 5000.0, 10000.0, 50000.0]


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_example_decks_sort_without_warnings(path):
    model = sort_deck(parse_file(path))
    # an example with implicit statements is told that they will be solved, nothing else
    assert [d.code for d in model.warnings] == ["implicit-loop"] * len(model.loops)
    assert model.states


def test_uses_maps_every_statement_to_what_it_reads():
    model = sort_text("CON(K)\nA = -K*X\nV = INT(A, 0.)\nX = INT(V, K)\nFIN(T, 1.)\nEND\n2.\n")
    assert model.uses == {"A": ("K", "X"), "V": ("A",), "X": ("V", "K")}
    assert model.levels == (("T", "K", "V", "X"), ("A",))


def test_lcv_is_an_input_of_its_statement():
    model = sort_text("ON: Y = 2.*T\nON = T .GT. 0.5\nOUT(Y)\nFIN(T, 1.)\nEND\n")
    assert [a.target for a in model.order] == ["ON", "Y"]
    assert model.uses["Y"] == ("ON", "T")


def test_ic_may_use_constants_and_time_only_algebraics():
    model = sort_text("CON(H)\nX0 = 2.*H + T\nX = INT(1.0, X0)\nFIN(T, 1.)\nEND\n3.\n")
    assert describe(model)["states"][0]["initial_values"] == [6.0]


# ------------------------------------------------------------------ diagnostics


def test_undefined_name_with_a_suggestion_and_the_column():
    (d,) = errors_of("CON(GAIN)\nY = GAIM*T\nOUT(Y)\nFIN(T, 1.)\nEND\n2.\n")
    assert d.code == "undefined-name" and d.line == 2 and d.column == 5
    assert "did you mean GAIN?" in d.message


def test_a_table_name_read_as_a_variable():
    text = "CFN(F)\nY = F*T\nOUT(Y)\nFIN(T, 1.)\nEND\n0. 0. 1. 1.\n"
    (d,) = errors_of(text)
    assert d.code == "undefined-name" and "read it with FUN(F, X)" in d.message


def test_all_sort_errors_are_reported_together():
    text = "\n".join(["Y = Z + Q", "Z = Y", "Y = 1.", "X = INT(X, X)", "OUT(Y, X)", "END"])
    found = sorted((d.code, d.line) for d in errors_of(text, strict=True))
    assert found == [("algebraic-loop", 1), ("duplicate-name", 3), ("missing-fin", 6), ("undefined-name", 1)]


def test_loop_is_checked_once_names_are_known():
    (d,) = errors_of("A = B + 1.\nB = C*2.\nC = A - T\nOUT(A)\nFIN(T, 1.)\nEND\n", strict=True)
    assert d.code == "algebraic-loop" and d.line == 1
    assert "A -> B -> C -> A" in d.message
    assert [n.split(":")[0] for n in d.notes[:3]] == ["line 1", "line 2", "line 3"]
    assert "INT" in d.notes[-1]


def test_an_int_breaks_the_loop():
    model = sort_text("A = -B\nB = INT(A, 1.)\nFIN(T, 1.)\nEND\n")
    assert model.state_names == ("B",) and [a.target for a in model.order] == ["A"]


def test_ic_reading_a_state_is_an_error():
    (d,) = errors_of("V = INT(-1., 0.)\nW = 2.*V\nX = INT(V, W)\nFIN(T, 1.)\nEND\n")
    assert d.code == "ic-depends-on-state" and d.line == 3 and "W (computed from states)" in d.message


def test_reserved_t_and_unused_and_missing_end():
    (d,) = errors_of("T = 1.\nFIN(T, 1.)\nEND\n")
    assert d.code == "reserved-name"
    model = sort_text("X = INT(1., 0.)\nFIN(T, 1.)\n")
    assert [w.code for w in model.warnings] == ["unused-variable", "missing-end"]


def test_special_names_are_never_unused():
    model = sort_text("CON(DT, RTOL)\nX = INT(1., 0.)\nDTMAX = 0.1\nOUT(X)\nFIN(T, 1.)\nEND\n.01 1E-8\n")
    assert model.warnings == ()


SHIPPED = sorted(p for folder in ("decks", "tests/fit/decks") for p in (ROOT / folder).rglob("*") if p.suffix in (".deck", ".csmp"))


def test_uses_are_the_reads_of_the_expanded_statements_of_every_shipped_deck():
    # the read check's walk is reused for the statements the expansion leaves as they were
    sorted_decks = 0
    for path in SHIPPED:
        try:
            model = sort_deck(parse_file(path))
        except DeckError:
            continue
        sorted_decks += 1
        first = {}
        for a in model.deck.assigns():
            first.setdefault(a.target, a)
        assert model.uses == {t: tuple(statement_reads(a)) for t, a in first.items()}, path
    assert sorted_decks > 30


def test_uses_of_library_forms_are_the_reads_of_what_they_expand_to():
    model = sort_text("CON(K)\nA = K*STEP(0.5) + PI\nV = INT(A, 0.)\nW = INT(DER(V), 0.)\nOUT(V, W)\nFIN(T, 1.)\nEND\n2.\n")
    assert model.uses["A"] == ("K", "T")
    assert model.uses["V"] == ("A",)
    assert model.uses["W"] == ("A",)  # DER(V): the derivative of the state V is A
