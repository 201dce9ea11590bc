"""The compiled engine: scalar kernels in plain Python that numba compiles when present."""
