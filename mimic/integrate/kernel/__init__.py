"""The engine's kernel: everything that runs in compiled code (numba ``nopython``).

Read in this order: :mod:`~.layout` (the records), :mod:`~.loop` (the run loop),
:mod:`~.rk` and :mod:`~.radau` (the methods), :mod:`~.control` (the step controller),
:mod:`~.field` (held and sliding fields), :mod:`~.roots` and :mod:`~.switching` (the
switching rules), :mod:`~.stiffness`, :mod:`~.breaks`, :mod:`~.memory`, :mod:`~.batch`
(many runs). :mod:`~.jit` is how it is compiled and cached. Importing this package does
not import numba; its modules do.
"""
