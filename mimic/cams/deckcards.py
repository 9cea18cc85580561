"""Deck cards for a cam law: the CON card, the "black box" statements and the data card.

The thesis decks (Appendices C, D, F) describe the cam profile as a black box between
the cam displacement XC and the follower: ``A = XC/V`` is the time into the return,
``DCS``/``VCS`` the return's displacement and velocity, and the FSW chain picks the
scan line (``DCF = XC - TR*V`` once the return is over) or the return. This module
writes those cards for any law, and :func:`swap_profile` puts them into a deck in
place of the deck's own, so one deck can be run with every law.

Cards follow Gunzelmann's layout: result name from column 10, expression from
column 19 (Section III.C).
"""

from __future__ import annotations

import re

from mimic.cams.laws import RiseLaw
from mimic.cams.returns import cycloidal_constants, gauss_jordan, get_rise_law, monster_system
from mimic.cams.terms import deck_number
from mimic.errors import UsageError
from mimic.text import split_lines

PROFILE_CONSTANTS = ({"A5", "A4", "A3", "A2"}, {"C1", "C2", "C3", "C4"})

# The switch chain common to every law (Appendix C): before the cam has moved (XC < 0) the
# follower sits on XC + H, during the return on DCS, after it on the scan line SC.
_SWITCH_CHAIN = [
    ("SC", "XC-TR*V"),
    ("SC2", "XC"),
    ("VCT", "FSW(SC2,1DXC,VCS,VCS)"),
    ("VCF", "FSW(SC,VCT,1DXC,1DXC)"),
]
_DISPLACEMENT_CHAIN = [
    ("DCC", "SC"),
    ("XXXC", "XC+H"),
    ("DCT", "FSW(SC2,XXXC,DCS,DCS)"),
    ("DCF", "FSW(SC,DCT,SC,SC)"),
    ("DCF1", "DCF-5.0*T"),
]


def card(name: str, expression: str) -> str:
    """A statement card: name from column 10, expression from column 19."""
    return f"{'':9}{name:<9}{expression}"


def keyword_card(text: str) -> str:
    """A card without a result (CON, PAR, ...): text from column 19."""
    return f"{'':18}{text}"


def _data(values) -> str:
    return "  ".join(f"{v:.10E}" for v in values)


def deck_cards(law: str, tr: float = 0.2, vs: float = 5.0, h: float = 6.0) -> tuple[list[str], list[str], list[str]]:
    """``(con_cards, statements, data_cards)`` of the black box for ``law``.

    ``polynomial`` gives Appendix C's cards with MONSTER's C5..C2 as A5..A2;
    ``cycloidal`` Appendix D's with K1..K4 as C1..C4; any other law of
    :data:`mimic.cams.RISE_LAWS` statements in ``U = A/TR`` with its pieces
    inlined (no CON card), the return being ``H + V*A - (H+V*TR)*s(U)``.
    """
    key = law.strip().lower()
    if key in ("polynomial", "monster", "7th-order"):
        c2, c3, c4, c5 = gauss_jordan(*monster_system(tr, vs, h))
        statements = [
            ("A", "XC/V"),
            ("C1", "(A5/6.0)*A*A*A*A*A*A"),
            ("C2", "(A4/5.0)*A*A*A*A*A"),
            ("C3", "(A3/4.0)*A*A*A*A"),
            ("C4", "(A2/3.0)*A*A*A"),
            ("VCS", "(C1+C2+C3+C4+V)*(1DXC/V)"),
            *_SWITCH_CHAIN,
            ("C5", "(A5/42.)*A*A*A*A*A*A*A"),
            ("C6", "(A4/30.0)*A*A*A*A*A*A"),
            ("C7", "(A3/20.)*A*A*A*A*A"),
            ("C8", "(A2/12.)*A*A*A*A"),
            ("DCS", "C5+C6+C7+C8+XC+H"),
            *_DISPLACEMENT_CHAIN,
        ]
        return [keyword_card("CON(A5,A4,A3,A2)")], [card(*s) for s in statements], [_data([c5, c4, c3, c2])]
    if key == "cycloidal":
        k = cycloidal_constants(tr, vs, h)
        statements = [
            ("A", "XC/V"),
            ("VCS", "((-C1/C2)*COS(C2*A)+C1*C3)*1DXC/V"),
            *_SWITCH_CHAIN,
            ("DCS", "(-C1/(C2*C2))*SIN(C2*A)+C1*C3*A+C4"),
            *_DISPLACEMENT_CHAIN,
        ]
        return [keyword_card("CON(C1,C2,C3,C4)")], [card(*s) for s in statements], [_data([k["K1"], k["K2"], k["K3"], k["K4"]])]
    rise = get_rise_law(key)
    statements = [("A", "XC/V"), ("U", "A/TR"), *_piece_statements(rise)]
    statements += [
        ("VCS", "(V-(H+V*TR)*DSU/TR)*1DXC/V"),
        *_SWITCH_CHAIN,
        ("DCS", "H+V*A-(H+V*TR)*SU"),
        *_DISPLACEMENT_CHAIN,
    ]
    return [], [card(*s) for s in statements], []


def _piece_statements(rise: RiseLaw) -> list[tuple[str, str]]:
    """``SU`` = s(U) and ``DSU`` = ds/dU, one statement per piece, joined by an FSW chain."""
    if len(rise.segments) == 1:
        piece = rise.segments[0].s
        return [("SU", piece.deck_text("U")), ("DSU", piece.derivative().deck_text("U"))]
    out = []
    for i, seg in enumerate(rise.segments, start=1):
        out.append((f"SU{i}", seg.s.deck_text("U")))
        out.append((f"DSU{i}", seg.s.derivative().deck_text("U")))
    n = len(rise.segments)
    for prefix in ("SU", "DSU"):
        # SU = SU1 below the first edge, else the rest of the chain, one card per edge.
        following = f"{prefix}{n}"
        for i in range(n - 1, 0, -1):
            name = prefix if i == 1 else f"{prefix}X{i}"
            edge = deck_number(rise.segments[i - 1].end)
            out.append((name, f"FSW(U-{edge},{prefix}{i},{following},{following})"))
            following = name
    return out


# --------------------------------------------------------------------------- swapping a deck's profile

_CON = re.compile(r"^\s*CON\s*\(([^)]*)\)\s*$", re.IGNORECASE)
_GUARD = re.compile(r"^\s*(PAR|CFN)\s*\(", re.IGNORECASE)


def _names(match) -> set[str]:
    return {n.strip().upper() for n in match.group(1).split(",") if n.strip()}


def swap_profile(deck_text: str, law: str, tr: float | None = None, vs: float | None = None, h: float | None = None) -> str:
    """The deck with its black box (and profile CON card and data card) replaced by ``law``'s.

    The black box is the run of statement cards after the ``*EQUATION OF MOTION FOR BLACK
    BOX`` comment card up to the next comment card, as in the thesis decks. ``tr``, ``vs``,
    ``h`` default to the deck's own ``CON(TR,V,H)`` data card.
    """
    lines = split_lines(deck_text)
    end = next((i for i, line in enumerate(lines) if line.strip().upper() == "END"), None)
    if end is None:
        raise UsageError("the deck has no END card, so its data cards cannot be found")
    data_rows = [i for i in range(end + 1, len(lines)) if lines[i].strip() and not lines[i].startswith(("*", "<"))]

    con_rows, profile_con, kinematics = [], None, None
    for i in range(end):
        match = _CON.match(lines[i])
        if match:
            names = _names(match)
            if names in PROFILE_CONSTANTS:
                profile_con = (i, len(con_rows))
            if names == {"TR", "V", "H"}:
                kinematics = len(con_rows)
            con_rows.append(i)
        elif _GUARD.match(lines[i]) and profile_con is None:
            raise UsageError("a PAR or CFN card before the cam-profile CON card: cannot tell which data card is the profile's")
    if kinematics is not None and kinematics < len(data_rows):
        values = [float(x) for x in lines[data_rows[kinematics]].split()]
        tr = values[0] if tr is None else tr
        vs = values[1] if vs is None else vs
        h = values[2] if h is None else h
    if None in (tr, vs, h):
        raise UsageError("give tr, vs and h: the deck has no CON(TR,V,H) data card")

    box = next((i for i, line in enumerate(lines[:end]) if line.startswith("*") and "BLACK BOX" in line.upper()), None)
    if box is None:
        raise UsageError("the deck has no '*EQUATION OF MOTION FOR BLACK BOX' card to replace")
    box_end = next((i for i in range(box + 1, end) if lines[i].startswith("*")), end)

    con_cards, statements, data_cards = deck_cards(law, tr, vs, h)
    replace: dict[int, list[str]] = {box: [f"*EQUATION OF MOTION FOR BLACK BOX ({law.upper()} RETURN)"]}
    for i in range(box + 1, box_end):
        replace[i] = []
    replace[box_end - 1] = replace[box_end - 1] + statements
    if profile_con is not None:
        row, ordinal = profile_con
        replace[row] = con_cards
        if ordinal < len(data_rows):
            replace[data_rows[ordinal]] = data_cards
    elif con_cards:
        # A deck without a profile CON card: the new one goes before the first PAR card's data.
        last_con = con_rows[-1] if con_rows else box
        replace[last_con] = [lines[last_con], *con_cards]
        if len(con_rows) <= len(data_rows):
            at = data_rows[len(con_rows) - 1] if con_rows else end
            replace[at] = [lines[at], *data_cards]
    out = []
    for i, line in enumerate(lines):
        out.extend(replace.get(i, [line]))
    return "\n".join(out) + "\n"
