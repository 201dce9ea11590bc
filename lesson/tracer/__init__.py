"""The tracer: surfaces built from the formula modules, scenes that rays bounce around, scene files.

It imports the formula modules (`lesson.plane`, `lesson.sphere`, ...) and
nothing above them.
"""
