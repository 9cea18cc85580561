"""A Lark tree to IR, one method per grammar rule: the dispatch both front ends share.

As lark's ``Transformer`` and ``Interpreter`` do it: the rule's name (``tree.data``, an
alias such as ``-> binary`` included) chooses the method ``_<rule>``, which gets the
rule's children; a rule without a method goes to :meth:`Rules.__default__`. The methods
call :meth:`Rules.build` on the children they descend into (top-down, so a builder can walk
a long chain without recursion). Lark itself is not imported here: ``mimic --help``
should not pay for it.
"""

from __future__ import annotations


class Rules:
    """Subclass with one ``_<rule>(children)`` method per grammar rule."""

    def build(self, tree):
        method = getattr(self, "_" + tree.data, None)
        if method is None:
            return self.__default__(tree)
        return method(tree.children)

    def __default__(self, tree):
        raise AssertionError(f"grammar rule {tree.data} has no builder")  # pragma: no cover - every rule has one
