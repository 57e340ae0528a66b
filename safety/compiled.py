"""The decorator of the every-tick arithmetic: numba's nopython compilation, cached on disk.

The gate's parts run per joint on every tick. In Python each part cost 1-5 us for 7 joints and
numpy's per-call overhead on 7 values is no cheaper; compiled, a part costs about its call
(0.4-1 us). The first run compiles (a few seconds) and caches the machine code beside the sources,
so later processes load it. The error model stays Python's: a division by zero raises, as it did
on floats, and the gate turns it into a controlled stop.
"""
from numba import njit

kernel = njit(cache=True, nogil=True)
