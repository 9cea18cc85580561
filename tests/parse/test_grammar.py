"""The grammar of one card (deck.lark) and the IR it builds: numbers, names, precedence."""

import pytest

from mimic import ir
from mimic.parse import expr_text
from mimic.parse.build import CardSyntaxError, parse_statement


def rhs(text: str) -> ir.Expr:
    statement = parse_statement(f"Y = {text}", 1)
    assert isinstance(statement, ir.Assign)
    return statement.expr


@pytest.mark.parametrize(
    "text, value",
    [("5.", 5.0), (".4", 0.4), ("1.0E-3", 1.0e-3), ("2.5E+08", 2.5e8), ("1.0E4", 1.0e4), ("1E4", 1.0e4), ("0.0", 0.0)],
)
def test_fortran_numbers_are_numbers(text, value):
    node = rhs(text)
    assert isinstance(node, ir.Num)
    assert node.value == pytest.approx(value, rel=1e-15)
    assert node.text == text  # kept as punched


@pytest.mark.parametrize("text", ["1DXC", "2DXD", "1E4X", "2E", "X_1", "_TMP", "dcf1"])
def test_names_may_start_with_digits(text):
    node = rhs(text)
    assert isinstance(node, ir.Name)
    assert node.name == text.upper()


def test_precedence_follows_fortran():
    # -A**2 is -(A**2); ** is right associative; * binds tighter than +.
    assert rhs("-A**2") == ir.Unary("-", ir.Binary("**", ir.Name("A", rhs("-A**2").operand.left.loc), rhs("-A**2").operand.right, rhs("-A**2").operand.loc), rhs("-A**2").loc)
    power = rhs("2**3**2")
    assert isinstance(power.right, ir.Binary) and power.right.op == "**"
    total = rhs("A+B*C-D")
    assert total.op == "-" and total.left.op == "+" and total.left.right.op == "*"


def test_subtraction_and_division_are_left_associative():
    node = rhs("A-B-C")
    assert node.op == "-" and isinstance(node.left, ir.Binary) and node.left.op == "-"
    node = rhs("A/B/C")
    assert node.op == "/" and node.left.op == "/"


@pytest.mark.parametrize(
    "text, op",
    [("X.GT.0", "GT"), ("X > 0", "GT"), ("X .ge. 0", "GE"), ("X>=0", "GE"), ("X.LT.0", "LT"), ("X<0", "LT"),
     ("X.LE.0", "LE"), ("X<=0", "LE"), ("X.EQ.0", "EQ"), ("X==0", "EQ"), ("X.NE.0", "NE"), ("X/=0", "NE")],
)  # fmt: skip
def test_relations_in_both_spellings(text, op):
    node = rhs(text)
    assert isinstance(node, ir.Compare) and node.op == op


def test_logical_operators_become_calls_and_chains_flatten():
    node = rhs("A .GT. 1 .AND. B .LT. 2 .AND. .NOT. C .OR. D")
    assert isinstance(node, ir.Call) and node.func == "OR"
    conjunction, d = node.args
    assert conjunction.func == "AND" and len(conjunction.args) == 3
    assert conjunction.args[2].func == "NOT"
    assert d == ir.Name("D", d.loc)


def test_relation_between_numbers_starting_with_dots():
    node = rhs("1.GT.2")  # '1.' is not taken as a number when .GT. follows
    assert isinstance(node, ir.Compare) and node.left.value == 1.0 and node.right.value == 2.0


def test_calls_take_any_number_of_arguments_and_are_upper_cased():
    node = rhs("max(a, b, c, 1DXC)")
    assert node.func == "MAX" and [a.name for a in node.args] == ["A", "B", "C", "1DXC"]
    assert rhs("f()").args == ()


def test_card_form_and_free_form_give_the_same_statement():
    card = parse_statement("         XD       INT(1DXD,SP3)", 7)
    free = parse_statement("XD = INT(1DXD, SP3)", 7)
    col17 = parse_statement("          XD    = INT(1DXD,SP3)", 7)
    for s in (card, free, col17):
        assert s.target == "XD" and expr_text(s.expr) == "INT(1DXD, SP3)"
    assert card.loc == ir.Loc(7, 10) and col17.loc == ir.Loc(7, 11) and free.loc == ir.Loc(7, 1)
    assert card.expr.loc == ir.Loc(7, 19)  # columns are the deck's columns


def test_free_form_logical_control_field():
    s = parse_statement("slip: ff = mu*n", 3)
    assert s.lcv == "SLIP" and s.target == "FF"


@pytest.mark.parametrize(
    "text, kind, fields",
    [
        ("CON(TR,V,H)", ir.Con, ("TR", "V", "H")),
        ("par(kmc)", ir.Par, ("KMC",)),
        ("CFN(F1,F2)", ir.Cfn, ("F1", "F2")),
        ("OUT(T,XD1)", ir.Out, ("T", "XD1")),
        ("PLO(T,XD1,XA)", ir.Plo, ("T", "XD1", "XA")),
    ],
)
def test_control_statements_with_name_lists(text, kind, fields):
    s = parse_statement(" " * 18 + text, 4)
    assert isinstance(s, kind) and s.names == fields and s.loc == ir.Loc(4, 19)


def test_fin_stp_hdr_end():
    fin = parse_statement("FIN(T,.4)", 1)
    assert fin.variable == "T" and fin.limit.value == pytest.approx(0.4)
    stp = parse_statement("STP(T,.20,-.30)", 1)
    assert (stp.variable, stp.low, stp.high) == ("T", pytest.approx(0.2), pytest.approx(-0.3))
    hdr = parse_statement("HDR(TIME,X-DISP,END,1DXD)", 1)
    assert hdr.words == ("TIME", "X-DISP", "END", "1DXD")
    assert parse_statement("   end  ", 1) == "END"


def test_keywords_are_whole_words_only():
    s = parse_statement("CONX = FINAL + 1", 1)
    assert s.target == "CONX" and expr_text(s.expr) == "FINAL+1"


@pytest.mark.parametrize(
    "text, column, fragment",
    [
        ("Y = (X+1", 9, "expected"),
        ("Y = __import__('os')", 16, "unexpected character"),
        ("Y = X × 2", 7, "unexpected character '×'"),
        ("123 = 4", 1, "expected a name"),
        ("END X", 1, "control-statement keyword"),
        ("Y = X*/2", 7, "unexpected '/'"),
        ("FIN(T)", 6, "expected ','"),
        ("Y = A .GT. B .GT. C", 14, "unexpected"),
    ],
)
def test_syntax_errors_say_where_and_what_was_expected(text, column, fragment):
    with pytest.raises(CardSyntaxError) as info:
        parse_statement(text, 1)
    assert info.value.column == column
    assert fragment in info.value.message


def test_unexpected_end_of_card_is_named():
    with pytest.raises(CardSyntaxError) as info:
        parse_statement("Y = X +", 1)
    assert "the card ended too soon" in info.value.message and info.value.column == 8


@pytest.mark.parametrize(
    "text",
    ["(A5/6.0)*A*A", "-(C*V+K*X)/M", "A-(B-C)", "A/(B*C)", "2**3**2", "(2**3)**2", "(-A)**2", "-A**2",
     "X-(-LO)", "FSW(1DXD, FDD, 0., -FDD)", "A .GT. B+1", "AND(A .GT. 1, B)", "A*(B .LT. C)", "1.0E-3*SIN(161.5676*XC)"],
)  # fmt: skip
def test_expr_text_reparses_to_the_same_tree(text):
    def strip(node):  # the tree without locations
        if isinstance(node, ir.Num):
            return ("num", node.value)
        if isinstance(node, ir.Name):
            return ("name", node.name)
        if isinstance(node, ir.Unary):
            return ("unary", node.op, strip(node.operand))
        if isinstance(node, (ir.Binary, ir.Compare)):
            return (type(node).__name__, node.op, strip(node.left), strip(node.right))
        return ("call", node.func, tuple(strip(a) for a in node.args))

    tree = rhs(text)
    assert strip(rhs(expr_text(tree))) == strip(tree)


@pytest.mark.parametrize("text", [
    "WHEN(X .LT. 0.0) V = -E*V, X = 0.0",
    "                  WHEN (X.LT.0.0)  V=-E*V,X=0.0",  # card form: blanks are insignificant
    "when(x < 0.0) v = -e*v, x = 0.0",
])
def test_a_when_statement_holds_a_relation_and_its_resets(text):
    statement = parse_statement(text, 3)
    assert isinstance(statement, ir.When)
    assert expr_text(statement.condition) == "X .LT. 0.0" and statement.direction == -1
    assert [(r.state, expr_text(r.expr)) for r in statement.resets] == [("V", "-E*V"), ("X", "0.0")]
    assert statement.card.line == 3


def test_a_when_with_start_also_fires_at_the_first_time_and_prints_back_the_same():
    from mimic.parse.unparse import _statement_card

    start = parse_statement("WHEN(X .GT. 0.0, START) N = N + 1", 1)
    assert start.at_start and not parse_statement("WHEN(X .GT. 0.0) N = N + 1", 1).at_start
    again = parse_statement(_statement_card(start), 1)
    assert again.at_start and expr_text(again.condition) == "X .GT. 0.0"
    assert [(r.state, expr_text(r.expr)) for r in again.resets] == [("N", "N+1")]
    with pytest.raises(CardSyntaxError):
        parse_statement("WHEN(X .GT. 0.0, NOW) N = N + 1", 1)


@pytest.mark.parametrize("op, direction", [(".GT.", 1), (".GE.", 1), (".LE.", -1), (".EQ.", 0)])
def test_the_relation_gives_the_direction_of_the_crossing(op, direction):
    assert parse_statement(f"WHEN(T {op} TK) TK = TK + TS", 1).direction == direction


@pytest.mark.parametrize("text, code", [
    ("WHEN(X) V = -V", "when-condition"),
    ("WHEN(X .NE. 0.0) V = -V", "when-condition"),
    ("WHEN(X .LT. 0.0)", "syntax-error"),
    ("WHEN(X .LT. 0.0) V", "syntax-error"),
    ("WHEN = 1.0", "syntax-error"),
])
def test_a_when_statement_needs_a_relation_and_at_least_one_reset(text, code):
    with pytest.raises(CardSyntaxError) as caught:
        parse_statement(text, 1)
    assert caught.value.code == code
