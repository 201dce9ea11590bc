"""The compiled engine: scalar kernels in plain Python that numba compiles when present,
and vector loops over a block of rays (`lanes`, `wavefront`) that give the same bits."""
