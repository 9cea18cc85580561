"""A deck's IR written in either dialect: MIMIC cards (``mimic.parse.unparse``) or CSMP III
(``mimic.parse.csmp.unparse``), with the notes of what the target cannot say as written."""

from __future__ import annotations


def translated_text(deck, to: str) -> tuple[str, tuple[str, ...]]:
    """(deck text, notes) of ``deck`` (an ``ir.Deck``) in the dialect ``to``."""
    if to == "csmp":
        from mimic.parse.csmp.unparse import translate

        result = translate(deck)
        return result.text, result.notes
    from mimic.parse.unparse import deck_text, mimic_names, rename_deck

    renames = mimic_names(deck)
    notes = tuple(f"{old} is written {new} (a MIMIC control keyword)" for old, new in renames.items())
    return deck_text(rename_deck(deck, renames), comments=("translated by mimic: " + n for n in notes)), notes
