"""Reproductions of published results with mimic: ``gunzelmann`` (the 1982 cam thesis).

``mimic.reproduce.gunzelmann.reproduce(out_dir)`` writes ``report.md``, ``reproduce.json``
and the figures; the closed-form items are in :mod:`closed_form`, the simulated ones in
:mod:`simulated`, the thesis's printed numbers and words in :mod:`thesis_data`. The
references the items compare with are computed: the deck's natural modes from its Jacobian
(:mod:`linear`), the profiles' velocity reversals (:mod:`reversals`); what stays open is
searched for by :mod:`explain`. ``docs/reproduction.md`` describes the rules.
"""
