"""The one exception type for a user's mistake (bad input, unreachable task, infeasible request)."""


class UserError(Exception):
    """An error caused by the input, reported on one line and exit code 2 by the CLI."""
