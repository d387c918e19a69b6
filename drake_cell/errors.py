"""The one exception type of drake-cell."""


class DrakeCellError(ValueError):
    """Bad input, an unreachable task or an infeasible request, with a one-line message naming the field.

    The library raises it; the command line prints its message on one line and exits with code 2.
    """
