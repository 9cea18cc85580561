"""What the tests that send Ctrl-C to a command need of the child process."""

import signal


def ctrl_c_default():
    """In the child, before the command starts: SIGINT raises KeyboardInterrupt, as in a
    terminal, even where the test's worker process runs with SIGINT ignored (a child
    inherits that, and Python then leaves it ignored: the command would never see the
    signal the test sends, and the test would wait for it to end)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
