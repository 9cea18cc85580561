"""The deck's functions and the kernel's units handed to the kernel as addresses
(mimic.integrate.kernel.functions): what the kernel makes its function values from."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import mimic
from mimic.integrate import engine
from mimic.integrate.kernel import batch, jit

POLY = Path(__file__).resolve().parents[2] / "decks" / "polynomial.deck"


@pytest.mark.skipif(jit.DISABLED, reason="addresses are the compiled engine's")
def test_each_function_comes_with_its_wrapper_and_numbas_own_address():
    model = mimic.load(POLY)
    fns, _ = engine._functions(model.system.kernel, False)
    addrs = batch.kernel_functions(fns)
    assert addrs.shape == (2, 10) and addrs.dtype == np.int64 and addrs.flags.c_contiguous
    assert list(addrs[0, :4]) == [f.address for f in fns]
    # numba's own function behind each wrapper is found (a call then skips the wrapper)
    assert (addrs[1] != 0).all() and (addrs[1] != addrs[0]).all()
    assert batch.kernel_functions(fns) is addrs  # made once for the same functions
