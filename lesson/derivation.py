"""Derivations as steps: what each `derive_*` function returns.

A `Derivation` is an ordered list of named steps. A `Step` is one line of the
derivation, `lhs = expr`, with a sentence saying what it is; its `expr` is
written with the names of earlier steps (`t1 = (-b - sqrt(disc)) / (2 a)`),
and its `value` is the same expression in the inputs of the numpy function
alone (every earlier step substituted), ready for `sympy.lambdify`. An
`Identity` is a step that proves something: `lhs = rhs`, with `zero` the
difference that sympy simplified to 0 (`holds` says it did).

In Jupyter a step displays as its sentence and its formula (markdown with
LaTeX), as plain text elsewhere (`str`, and nbval's text comparison)::

    d = derive_quadratic()
    d.show("a", "b", "c0")          # one output per step
    for step in d: display(step)    # all of them
    d.steps["disc"].expr            # the step itself: b**2 - 4*a*c0
    d["disc"]                       # its value, in p0, v0, center, r

Nothing here imports sympy until a derivation is built.
"""


def _sstr(x):
    import sympy as sp

    if isinstance(x, sp.MatrixBase) and x.shape[1] == 1:  # a vector: one line, not a table
        return "(" + ", ".join(sp.sstr(e) for e in x) + ")"
    return sp.sstr(x)


def _latex(x):
    import sympy as sp

    return sp.latex(x)


def _entries(x):
    """The scalar entries of an expression, a Matrix, or a tuple of them."""
    import sympy as sp

    if isinstance(x, (tuple, list, sp.Tuple)):
        return [e for item in x for e in _entries(item)]
    if isinstance(x, sp.MatrixBase):
        return list(x)
    return [x]


class Step:
    """One step `lhs = expr` of a derivation, with the sentence that explains it."""

    kind = "step"

    def __init__(self, name, lhs, expr, sentence, value=None):
        self.name, self.lhs, self.expr, self.sentence = name, lhs, expr, sentence
        self.value = expr if value is None else value

    def formula(self):
        """The step as plain text: `lhs = expr`, or the expression alone."""
        return _sstr(self.expr) if self.lhs is None else f"{_sstr(self.lhs)} = {_sstr(self.expr)}"

    def latex(self):
        """The step as LaTeX (no dollar signs)."""
        return (
            _latex(self.expr) if self.lhs is None else f"{_latex(self.lhs)} = {_latex(self.expr)}"
        )

    def __str__(self):
        return f"{self.name}: {self.formula()}\n    {self.sentence}"

    __repr__ = __str__

    def _repr_markdown_(self):
        return f"{self.sentence}\n\n$${self.latex()}$$"


class Identity(Step):
    """A step that proves `lhs = rhs`: `zero`, their difference simplified, is 0."""

    kind = "identity"

    def __init__(self, name, lhs, rhs, sentence, zero):
        super().__init__(name, lhs, rhs, sentence, value=zero)
        self.rhs, self.zero = rhs, zero

    @property
    def holds(self):
        """True when every entry of the simplified difference is exactly 0."""
        return all(e == 0 for e in _entries(self.zero))

    def verdict(self):
        return "identity holds: 0" if self.holds else f"identity FAILS: {_sstr(self.zero)}"

    def __str__(self):
        return f"{self.name}: {self.verdict()}\n    {self.formula()}\n    {self.sentence}"

    __repr__ = __str__

    def _repr_markdown_(self):
        return f"**{self.verdict()}.** {self.sentence}\n\n$${self.latex()}$$"


class Derivation:
    """The ordered, named steps of one derivation (see the module docstring).

    `steps` maps names to steps in order; iterating gives the steps;
    `d[name]` is a step's `value`. `symbols` is the course's namespace
    (`lesson.symbols.symbols()`), whose definitions (f = p0 - center, ...) are
    substituted into every value.
    """

    def __init__(self, title):
        from .symbols import symbols

        self.title = title
        self.symbols = symbols()
        self.steps = {}
        self._definitions = []  # (symbol, expression) of the steps, in order

    # --- building --- #

    def _add(self, step):
        if step.name in self.steps:
            raise ValueError(f"{self.title}: a second step named {step.name!r}")
        self.steps[step.name] = step
        return step

    def define(self, name, lhs, expr, sentence, value=None):
        """A step that names something: `lhs` (a symbol, or a Matrix or tuple of them) = `expr`.

        Later steps may use lhs; their values get `expr` substituted for it.
        Returns lhs.
        """
        import sympy as sp

        for sym, meaning in zip(_entries(lhs), _entries(expr)):
            if isinstance(sym, sp.Symbol) and sym not in self.symbols.definitions:
                self._definitions.append((sym, meaning))
        self._add(
            Step(name, lhs, expr, sentence, value=self.value(expr) if value is None else value)
        )
        return lhs

    def state(self, name, expr, sentence, lhs=None, value=None):
        """A step that names nothing new (an equation, a condition). Returns expr."""
        self._add(
            Step(name, lhs, expr, sentence, value=self.value(expr) if value is None else value)
        )
        return expr

    def identity(self, name, lhs, rhs, sentence, zero):
        """A step proving lhs = rhs; `zero` is lhs - rhs as sympy simplified it."""
        return self._add(Identity(name, lhs, rhs, sentence, zero))

    def unfold(self, expr):
        """expr with the steps' definitions substituted, but f, e1, e2 kept (for identities)."""
        if isinstance(expr, (tuple, list)):
            return type(expr)(self.unfold(e) for e in expr)
        for sym, meaning in reversed(self._definitions):
            expr = expr.xreplace({sym: meaning})
        return expr

    def value(self, expr):
        """expr with every definition substituted: in the inputs of the numpy code alone."""
        if isinstance(expr, str):
            return self.steps[expr].value
        if isinstance(expr, (tuple, list)):
            return type(expr)(self.value(e) for e in expr)
        return self.unfold(expr).xreplace(self.symbols.definitions)

    # --- reading --- #

    def __getitem__(self, name):
        return self.steps[name].value

    def __iter__(self):
        return iter(self.steps.values())

    def __len__(self):
        return len(self.steps)

    def __contains__(self, name):
        return name in self.steps

    def names(self):
        return list(self.steps)

    @property
    def identities(self):
        """The identity steps, in order."""
        return [s for s in self if s.kind == "identity"]

    def only(self, *names):
        """The named steps, in the order given (for a notebook cell that shows a few)."""
        return [self.steps[name] for name in names]

    def show(self, *names):
        """Display the named steps (all if none are named), one output each."""
        from IPython.display import display

        for step in self.only(*names) if names else self:
            display(step)

    def __str__(self):
        return "\n".join([self.title] + [str(s) for s in self])

    __repr__ = __str__

    def _repr_markdown_(self):
        return "\n\n".join([f"**{self.title}**"] + [s._repr_markdown_() for s in self])
