"""The options every subcommand spells the same way, defined once.

* ``-o/--out PATH``: where a command writes (a folder for ``run``, ``reproduce``; a file
  for ``graph``, ``synth``). The old spellings (``--output``) stay as aliases.
* ``--json [FILE]``: JSON on stdout without a FILE, into FILE with one (``check``,
  ``run``, ``fit``).
* ``--rtol``, ``--atol``, ``--method``, ``--step``: the integrator, wherever a run
  happens. ``--step H`` is the fixed step of a fixed-step method (``rk4``); ``--dt`` is
  the output interval and nothing else.
* :func:`did_you_mean`: the one wording of a name that is not known.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from mimic.errors import UsageError, meant


class CommandParser(argparse.ArgumentParser):
    """A subcommand's parser whose ``epilog_factory`` (a function returning the epilog) runs
    only when its help is shown: a registry listed in ``--help`` (fit's effect kinds) is not
    imported to start every command."""

    def __init__(self, *args, epilog_factory=None, **kwargs):
        super().__init__(*args, **kwargs)
        self.epilog_factory = epilog_factory

    def format_help(self) -> str:
        if self.epilog_factory is not None:
            self.epilog, self.epilog_factory = self.epilog_factory(), None
        return super().format_help()

METHODS = ("auto", "dp5", "rk4", "radau")
FIXED_STEP_METHODS = ("rk4",)


def add_out(parser: argparse.ArgumentParser, what: str, *, metavar: str = "DIR", required: bool = False,
            aliases: tuple[str, ...] = ()) -> None:
    """``-o/--out PATH`` (plus the old spellings in ``aliases``)."""
    parser.add_argument("-o", "--out", *aliases, dest="out", metavar=metavar, required=required, help=what)


def add_json(parser: argparse.ArgumentParser, what: str) -> None:
    """``--json [FILE]``: ``args.json`` is None (absent), ``"-"`` (stdout) or the file."""
    parser.add_argument("--json", nargs="?", const="-", default=None, metavar="FILE",
                        help=f"{what}: on stdout, or into FILE when one is given")


def number(text: str) -> float:
    """An option's number in the one grammar (:mod:`mimic.numbers`: finite, no ``1_0``, no
    ``٣``), or argparse's one-line usage error."""
    from mimic.numbers import NumberError, value_of

    try:
        return value_of(text)
    except NumberError as exc:
        raise argparse.ArgumentTypeError(exc.reason) from None


def whole(low: int = 0, high: int | None = None):
    """An argparse type: a whole number from ``low`` to ``high`` in the one grammar."""
    from mimic.numbers import NumberError, whole_number

    def whole_option(text: str) -> int:
        try:
            return whole_number(text, low=low, high=high)
        except NumberError as exc:
            raise argparse.ArgumentTypeError(exc.reason) from None

    return whole_option


#: The largest random seed a command takes (numpy's generators take 0 .. 2**63 - 1).
MAX_SEED = 2**63 - 1


def add_limits(parser: argparse.ArgumentParser) -> None:
    """``--limit NAME=N`` (repeatable): raise one of the sizes :mod:`mimic.limits` bounds."""
    from mimic.limits import NAMES

    parser.add_argument("--limit", action="append", type=limit_setting, metavar="NAME=N",
                        help="raise a size limit (" + ", ".join(n.replace("_", "-") for n in NAMES) + "), e.g. --limit runs=1000000")


def limit_setting(text: str) -> tuple[str, int]:
    """A ``--limit`` value, or argparse's one-line usage error."""
    from mimic.limits import parse_setting

    try:
        return parse_setting(text)
    except UsageError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_solver(parser: argparse.ArgumentParser, *, rtol_default: float | None = None) -> None:
    """The integrator's options: tolerances, method and the fixed step."""
    group = parser.add_argument_group("integrator")
    shown = f"{rtol_default:g}" if rtol_default is not None else "the deck's RTOL, else 1e-6"
    group.add_argument("--rtol", type=number, default=rtol_default, help=f"relative error tolerance (default: {shown})")
    group.add_argument("--atol", type=number, help="absolute error tolerance (default: the deck's ATOL, else 1e-9)")
    group.add_argument("--method", default="auto", type=method_name,
                       help="auto (default): Dormand-Prince 5(4), moving each run to Radau IIA where it is stiff "
                            "and back; dp5: Dormand-Prince alone; radau: Radau IIA order 5 (implicit, for stiff "
                            "decks); rk4: classical RK4 with the fixed step --step")
    group.add_argument("--step", type=number, metavar="H",
                       help="the fixed step of --method rk4 (default: the deck's DTMAX); not the output interval --dt")


ADAPTIVE_METHODS = ("auto", "dp5", "radau")


def add_adaptive_solver(parser: argparse.ArgumentParser, *, rtol: float, atol: float, what: str) -> None:
    """Tolerances and method of a command whose runs must follow the data's times closely
    (``fit``, ``synth``): adaptive methods only (a fixed step has no error control)."""
    group = parser.add_argument_group("integrator")
    group.add_argument("--rtol", type=number, default=rtol, help=f"relative error tolerance of {what} (default {rtol:g})")
    group.add_argument("--atol", type=number, default=atol, help=f"absolute error tolerance of {what} (default {atol:g})")
    group.add_argument("--method", default="auto", type=adaptive_method_name,
                       help="auto (default): Dormand-Prince 5(4), moving a run to Radau IIA where it is stiff; "
                            "dp5: Dormand-Prince alone; radau: Radau IIA order 5")


def adaptive_method_name(text: str) -> str:
    """An adaptive integration method's name, or a usage error with the closest one."""
    name = text.strip().lower()
    if name not in ADAPTIVE_METHODS:
        raise argparse.ArgumentTypeError(did_you_mean("method", text, ADAPTIVE_METHODS))
    return name


def positive_tolerances(args) -> None:
    """``--rtol``/``--atol`` positive, in words."""
    for name in ("rtol", "atol"):
        value = getattr(args, name)
        if not value > 0:
            raise UsageError(f"--{name} must be positive, got {value:g}")


def method_name(text: str) -> str:
    """An integration method's name, or a usage error with the closest one."""
    name = text.strip().lower()
    if name not in METHODS:
        raise argparse.ArgumentTypeError(did_you_mean("method", text, METHODS))
    return name


def solver_keywords(args, model=None) -> dict:
    """``Model.simulate`` keywords from the integrator options, checked in words.

    A fixed-step method takes ``--step`` or else the deck's DTMAX; without either it is a
    usage error, never DT (the output interval is no step size)."""
    for name in ("rtol", "atol", "step", "dt"):
        value = getattr(args, name, None)
        if value is not None and not value > 0:
            raise UsageError(f"--{name} must be positive, got {value:g}")
    method = getattr(args, "method", "auto")
    step = getattr(args, "step", None)
    if step is not None and method not in FIXED_STEP_METHODS:
        raise UsageError(f"--step is the step of a fixed-step method (--method {' or '.join(FIXED_STEP_METHODS)}); "
                         f"{method} chooses its own steps (use --rtol/--atol)")
    if method in FIXED_STEP_METHODS and step is None:
        dtmax = _deck_dtmax(model)
        if dtmax is None:
            raise UsageError(f"--method {method} needs a fixed step: give --step H (e.g. --step 1e-5) "
                             "or DTMAX in the deck; the output interval --dt is not a step")
        step = dtmax
    return {"rtol": getattr(args, "rtol", None), "atol": getattr(args, "atol", None), "method": method, "h": step}


def _deck_dtmax(model) -> float | None:
    if model is None:
        return None
    try:
        specials = model.system.specials([model.run_parameters()[0][n] for n in model.system.param_names])
    except Exception:  # the deck's DTMAX cannot be known before the run: no default
        return None
    value = specials.get("DTMAX")
    return float(value) if value is not None else None


def did_you_mean(what: str, name: str, known, *, listed: bool = True) -> str:
    """``unknown law 'cycloid'; did you mean cycloidal?`` (and the known names when
    there are few enough to read)."""
    known = list(known)
    hint = meant(str(name), known)
    text = f"unknown {what} {name!r}"
    if hint:
        text += f"; did you mean {hint}?"
    elif listed and known and len(known) <= 30:
        text += f" (known: {', '.join(known)})"
    return text


def existing_deck(path: str) -> Path:
    """``path`` as a Path if it is a file; a missing deck, or a folder, is a usage error (exit 2)."""
    deck = Path(path)
    if deck.is_dir():
        decks = sorted(p.name for p in deck.iterdir() if p.suffix.lower() in (".deck", ".csmp"))[:5]
        inside = f" (decks in it: {', '.join(decks)})" if decks else ""
        raise UsageError(f"{path} is a folder, not a deck file{inside}")
    if not deck.is_file():
        raise UsageError(f"no such deck file: {path}")
    return deck
