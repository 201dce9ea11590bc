"""The compiled engine: scalar kernels in plain Python that numba compiles when present,
and vector loops over a block of rays (`lanes`) that give the same bits."""
