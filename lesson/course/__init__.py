"""The course around the library: self-checks, figures, widget panels, the student-copy generator.

The top layer: it may import everything below it (numerics, tracer,
formulas); nothing below imports it.
"""
