"""The exceptions of drake-cell: one base type, and the kinds a caller may want to tell apart.

Every error caused by the input is a DrakeCellError (a ValueError) with a one-line message naming the field or
the value and what was expected; the command line prints it on one line and exits with code 2. Catching
DrakeCellError catches every kind below.
"""


class DrakeCellError(ValueError):
    """Bad input, an unreachable task or an infeasible request, with a one-line message naming the field."""


class PresetError(DrakeCellError):
    """A preset or its URDF that does not describe a cell drake-cell can model: a field, a value, a link, a joint."""


class TaskError(DrakeCellError):
    """A task the cell cannot do as asked: a via-point out of the robot's reach, an IK with no solution."""


class InfeasibleError(DrakeCellError):
    """A request that no motion meets: a cycle time too short for the drives' limits or the minimum segment time."""


def expect_type(value: object, expected: type | tuple[type, ...], what: str) -> None:
    """DrakeCellError unless ``value`` is an instance of ``expected``: a wrong type at the Python API's boundary,
    named as the command line names a wrong option (``what``: the argument's name)."""
    if isinstance(value, expected) and not (isinstance(value, bool) and bool not in _types(expected)):
        return
    names = " or ".join(t.__name__ for t in _types(expected))
    shown = repr(value)
    shown = shown if len(shown) <= 60 else shown[:57] + "..."
    raise DrakeCellError(f"{what}: expected {names}, got {type(value).__name__} {shown}")


def _types(expected: type | tuple[type, ...]) -> tuple[type, ...]:
    return expected if isinstance(expected, tuple) else (expected,)
