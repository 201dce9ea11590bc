"""Numerical honesty: the stiff cases, their exact answers, and the report of error against time.

It imports the tracer and the formula modules, never the course.
"""
