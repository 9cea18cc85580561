"""The records the kernel works on: a run as a few arrays, and where everything is in them.

A run between two iterations of the loop is a :class:`Run` of raw pointers to eight
arrays (one row each of the batch's arrays, :mod:`mimic.integrate.engine`) and their
capacities: ``fa`` its floats, ``ia`` its integers, ``ca`` its complex numbers (the
implicit method's complex factor), the event log ``ev`` (time, crossing, old mode, new
mode), the method switches ``sw``, the breaking times ``bk`` (the delays' points, then
all of them merged) and the memory ``hist``, ``hi`` (:mod:`~mimic.integrate.kernel.memory`).
Few of them, because numba passes every field of a record as separate arguments to every
function of the kernel (a record of many arrays made the kernel's compilation five times
slower), and pointers, because an array passed on costs two reference counts per call.

``fa`` and ``ia`` begin with the run's scalars (``fa[T]``, ``ia[STEPS]``, at the slots
named here, compile-time constants in the kernel); then come the vectors and matrices
named by the ``F_*``, ``I_*`` indices below (the state, the field's values, the modes,
work arrays, the outputs, the chattering guard, the implicit method's memory, the deck's
flags), at the offsets of a table in ``ia`` that :func:`plan` computes from the sizes
(``fv``/``fm``/``iv_``/``im`` of :mod:`~mimic.integrate.kernel.access` read them).
"""

from __future__ import annotations

from collections import namedtuple

# ----------------------------------------------------------------------------- fa: float scalars
T = 0  # the run's time (s)
H = 1  # the next step (s)
TIME_CHECKED = 2  # time-only crossings have no zero before this time
EVENT_T = 3  # the event the trial step holds: its time (the far end of its root's bracket)
SCHED_T = 4  # the next zero of the time-only crossings flagged in I_SCHED
T0 = 5
T_END = 6
RTOL = 7
ATOL = 8
DTMAX = 9  # inf: none
DTMIN = 10
H_FIXED = 11  # a fixed-step method's step (s); NaN: adaptive
SLIDING_TIME = 12
H_MIN = 13
H_MAX = 14
FAULT_T = 15  # the time of a failure
FAIL_X = 16  # a number of the failure message (a step size)
CHATTER_SPAN = 17  # the chattering guard's span (s)
LAST_HLAMB = 18  # the stiffness monitor's last h*|lambda|
H_EXPLICIT = 19  # the explicit step when the run last moved to the implicit method
IMPLICIT_SPAN = 20  # the time the implicit method covered since
T_NEW = 21  # the end of the trial step in progress
BREAK_TOL = 22  # breaking points closer than this are one
NEWTON_TOL = 23  # the implicit method's Newton tolerance
LU_H = 24  # the step of the implicit method's factors (NaN: none)
PREV_T = 25  # the implicit method's last accepted step: start and length
PREV_H = 26
LAST_T = 27  # the implicit method's last call: start, end
LAST_T_NEW = 28
SCHED_LO = 29  # the near end of the scheduled zero's bracket: output times from there follow the zero
EVENT_LO = 30  # the near end of the event's bracket: output times from there follow the event
# A fixed step's error estimate, watched (never acting on the step): its largest norm (1:
# the tolerance), the end and length of that step and its h*|lambda| (the driver's warning)
WATCH_WORST = 31
WATCH_T = 32
WATCH_H = 33
WATCH_HLAMB = 34
NF = 35

# ----------------------------------------------------------------------------- ia: integer scalars
STARTED = 0  # the initial point has been set up
STATUS = 1  # RUNNING, DONE, FINISHED (at a FIN crossing) or FAILED
FAIL = 2  # the failure's code (F_*)
FAIL_ARG = 3  # a crossing or event index of the failure
FAIL_ARG2 = 4  # a count of the failure
METHOD = 5  # the method in use (DP5, RK4, RADAU)
AUTO = 6  # 1: the run may switch between DOPRI5 and Radau IIA (method "auto")
ITER = 7  # iterations so far
MAX_STEPS = 8
EVENT_FIRST = 9  # the crossing whose root is the event's (the earliest)
HAS_SCHED = 10
I_BREAK = 11  # the next breaking time
AT_BREAK = 12  # the step just accepted ended on a delay's breaking point
OUT_K = 13  # outputs written
OUT_N = 14  # output times of the run
N_EV = 15  # events logged
STEPS = 16
REJECTED = 17
NFEV = 18
INTERIOR_EVALS = 19  # evaluations of the interior test (crossings looked at inside a step)
ROOT_EVALS = 20
TIME_SEARCH = 21
ACCEPTED = 22  # the stiffness monitor: accepted steps since its last reset
STIFF_COUNT = 23
NONSTIFF_COUNT = 24
BACK_COUNT = 25
IMPLICIT_STEPS = 26
EVERY = 27
MONITOR = 28  # 1: the stiffness test runs (adaptive methods)
N_SWITCH = 29  # method switches logged
N_BREAKS = 30  # breaking times (given and the delays', merged: bk[1])
N_GIVEN = 31  # given breaking times
N_DELAY_BREAKS = 32  # the delays' breaking points (bk[0])
SLIDING_FIELD = 33  # the field in use slides on some crossing
FIN_J = 34  # the crossing whose FIN ended the run
NEED = 35  # what the run waits for (NEED_*)
HAS_JAC = 36  # the deck's Jacobian is compiled (else differences of the field)
J_VALID = 37  # the implicit method holds a Jacobian
J_FRESH = 38  # ... computed at the current start
J_REFRESH = 39  # the last converged iteration was slow: a new Jacobian at the next step
HAS_PREV = 40  # the implicit method's last accepted step is known
HAS_LAST = 41  # the implicit method's last call is known
LAST_OK = 42  # ... and it converged
NJEV = 43
STEPPER_NFEV = 44  # evaluations of the implicit method's last call
FIELD_ID = 45  # changes whenever the field is made afresh (the implicit method restarts then)
STEPPER_FIELD = 46  # the field the implicit method's memory belongs to
FIELD_NFEV = 47  # evaluations of a sliding field not yet counted (counted with its next step)
N_TAUS = 48  # the run's distinct DLY times
BREAK_DEPTH = 49  # breaking points propagate to this depth: (order + 1) * N_TAUS
N = 50  # states
M = 51  # crossings
E = 52  # WHEN events
N_P = 53  # parameters
N_STATE_JS = 54  # state crossings (not time-only)
N_TIME_JS = 55  # time-only crossings
DG0_STATE = 56  # the crossings' slopes at the step start, F_DG0: DG0_NONE, DG0_ESTIMATED or DG0_EXACT
RESET_MADE = 57  # the last event's WHEN resets moved the state (the next step is chosen afresh)
MEMO_N = 58  # the time-only crossings' remembered evaluations held (F_MEMO_T, F_MEMO_G)
MEMO_EVALS = 59  # ... and made, since the search of the step began (kernel.roots.remembered)
NI = 60
TABLE = NI  # the offsets table: for item k, ia[TABLE + 3k] offset, ia[TABLE + 3k + 1], ia[TABLE + 3k + 2] shape

# ----------------------------------------------------------------------------- float items (fa)
# vectors of N
F_Y, F_F0, F_YNEW, F_FNEW, F_ERR, F_YT, F_DYT, F_DYT2, F_YT2, F_SY, F_SDY, F_YE, F_FO, F_FAULT_Y, F_PREV_Y, \
    F_LAST_Y, F_LAST_YNEW, F_Y0S = range(18)
# vectors of M
F_G0, F_LAM, F_FLAM, F_RAW, F_GNEW, F_GT, F_GT2, F_GC, F_SG, F_GO, F_FAULT_LAM = range(18, 29)
F_P = 29  # the run's parameters
F_OUT_T = 30  # its output times
F_GIVEN = 31  # its given breaking times
F_TAUS = 32  # its distinct DLY times, increasing
# matrices
F_K = 33  # (8, N): the trial step's stages (Radau IIA: its polynomial's coefficients in rows 0-2)
F_Z, F_W, F_F, F_DW, F_PREV_Q, F_LAST_Q = range(34, 40)  # (3, N): the implicit method's stages
F_J, F_LU = 40, 41  # (N, N)
F_GUARD = 42  # (M, CHATTER_EVENTS): the chattering guard's ring buffers
F_OUT_Y = 43  # (N, K)
F_OUT_LAM = 44  # (M, K)
F_YOLD = 45  # (N): the state at the start of the step just accepted
F_DG0, F_DG1 = 46, 47  # (M): the crossings' time derivatives at the step start and end
# The search of a step for the time-only crossings' zeros remembers every evaluation
# (MEMO + 2 of them, forgotten past that), each of all the crossings: times and rows
# (none without time-only crossings).
F_MEMO_T, F_MEMO_G = 48, 49  # (MEMO + 2), (MEMO + 2, M)
NF_ITEMS = 50

# ----------------------------------------------------------------------------- int items (ia)
I_M, I_VERDICT, I_SCHED, I_MT, I_JS, I_SM, I_FAULT_M, I_GUARD_N, I_GUARD_HEAD = range(9)  # vectors of M
# (I_VERDICT: the end test's verdict of each crossing in the trial step, mimic.integrate.rules)
I_TIME_ONLY, I_CAN_SLIDE, I_TERMINAL, I_ACTION = range(9, 13)  # the deck's crossing flags (M)
I_STATE_JS, I_TIME_JS = 13, 14  # the state / time-only crossings' indices
I_EV_CROSSING, I_EV_DIRECTION, I_EV_AT_START = 15, 16, 17  # per WHEN event (E)
I_PIV, I_PIVC = 18, 19  # (N): the implicit method's pivots
I_EV_TARGETS = 20  # (E, N): 1 where the event resets the state
I_OUT_M = 21  # (M, K)
I_EV_OP = 22  # (E): each WHEN event's relation (mimic.integrate.rules.OP_*)
NI_ITEMS = 23

C_LU = 0  # ca: the implicit method's complex factor (N, N)

# ----------------------------------------------------------------------------- codes
RUNNING, DONE, FINISHED, FAILED = 0, 1, 2, 3
# What advance() returns: the budget is spent, the run is over, or it waits for the caller.
YIELD, OVER, WAITING = 0, 1, 2
NEED_NOTHING, NEED_SPACE, NEED_JACOBIAN = 0, 1, 2
DP5, RK4, RADAU = 0, 1, 2
METHOD_NAMES = ("dp5", "rk4", "radau")
MODE_SLIDING = 2
DG0_NONE, DG0_ESTIMATED, DG0_EXACT = 0, 1, 2
CHATTER_EVENTS = 50  # this many events of one crossing within the chattering span is chattering
MEMO = 64  # the time-only crossings' search remembers this many evaluations (then forgets them)

# Failures (ia[FAIL]); the driver writes the message (mimic.integrate.engine.failure_message).
F_NONE = 0
F_INITIAL = 1  # the derivatives are not finite at the initial point
F_MAX_STEPS = 2
F_NEWTON = 3  # the implicit stage equations do not converge (FAIL_X: the step)
F_NONFINITE = 4  # a derivative is not finite at FAULT_T (F_FAULT_Y: the point)
F_UNDERFLOW = 5  # step-size underflow (FAIL_X: the step)
F_CHATTER = 6  # FAIL_ARG: the crossing; FAIL_ARG2: 1 when it is a WHEN event's (Zeno)
F_CASCADE = 7  # FAIL_ARG: the event; FAIL_ARG2: how often it fired
F_RESET_VALUE = 8  # a reset value is not finite (FAIL_ARG: the first event of the round)
F_AFTER_RESET = 9  # a derivative is not finite after the resets (FAIL_ARG: the first event)
F_AFTER_SWITCH = 10  # ... after the switch of crossing FAIL_ARG
F_AT_BREAK = 11  # ... at a delay's breaking point
F_LOG_FULL = 12  # the event log overflowed (room is made before each iteration: never)

#: A run: pointers to its floats, integers, complex numbers, event log ``(n_ev, 4)``, method
#: switches ``(n_sw, 2)``, breaking times ``(2, n_bk)`` and memory ``hist (n_hist, w_hist)``,
#: ``hi``; the capacities. Pointers, not arrays: numba counts references to every array a
#: function passes on, on entry and exit (two calls each, sixteen for eight arrays), which
#: cost more than a step's arithmetic.
Run = namedtuple("Run", ["fa", "ia", "ca", "ev", "sw", "bk", "hist", "hi", "n_ev", "n_sw", "n_bk", "n_hist",
                         "w_hist"])
#: The arrays of a batch of runs, a row per run (:func:`mimic.integrate.kernel.batch.run_of`).
Rows = namedtuple("Rows", ["fa", "ia", "ca", "ev", "sw", "bk", "hist", "hi"])


def plan(n_states: int, n_crossings: int, n_events: int, n_params: int, n_out: int, n_given: int, n_taus: int,
         n_state_js: int, n_time_js: int):
    """The offsets table of one run's arrays: ``(table, n_fa, n_ia, n_ca)``, the table a
    list of ``3 * (NF_ITEMS + NI_ITEMS)`` ints (offset, first and second dimension of each
    item; a vector's second dimension is 1)."""
    Nn, Mm, Ee = n_states, n_crossings, n_events
    shapes_f = [(Nn, 1)] * 18 + [(Mm, 1)] * 11 + [(n_params, 1), (n_out, 1), (n_given, 1), (n_taus, 1)]
    shapes_f += [(8, Nn)] + [(3, Nn)] * 6 + [(Nn, Nn)] * 2 + [(Mm, CHATTER_EVENTS), (Nn, n_out), (Mm, n_out)]
    shapes_f += [(Nn, 1), (Mm, 1), (Mm, 1)]
    n_memo = MEMO + 2 if n_time_js else 0
    shapes_f += [(n_memo, 1), (n_memo, Mm)]
    shapes_i = [(Mm, 1)] * 13 + [(n_state_js, 1), (n_time_js, 1)] + [(Ee, 1)] * 3 + [(Nn, 1)] * 2
    shapes_i += [(Ee, Nn), (Mm, n_out), (Ee, 1)]
    assert len(shapes_f) == NF_ITEMS and len(shapes_i) == NI_ITEMS
    table = []
    off = NF
    for a, b in shapes_f:
        table += [off, a, b]
        off += a * b
    n_fa = off
    off = TABLE + 3 * (NF_ITEMS + NI_ITEMS)
    for a, b in shapes_i:
        table += [off, a, b]
        off += a * b
    n_ia = off
    return table, n_fa, n_ia, Nn * Nn
