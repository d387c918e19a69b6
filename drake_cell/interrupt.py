"""Ctrl-C across the solvers: a SIGINT that the command line saw, raised again where a solver let it pass.

The command line's handler raises KeyboardInterrupt wherever Python runs. Inside a solver's callback the solver
wraps it in its own error, which ends the command all the same; but where C++ calls Python for something else (a
log line, as SNOPT ends), the interrupt can be swallowed (seen once in CI: a sweep ran on to its end and exit 0).
Each solve raises it again as soon as its solver returns.
"""

from __future__ import annotations

_pending = False


def note() -> None:
    """A SIGINT arrived (the command line's handler)."""
    global _pending
    _pending = True


def clear() -> None:
    """No SIGINT pending (the command line, as it ends)."""
    global _pending
    _pending = False


def raise_if_pending() -> None:
    """KeyboardInterrupt if a SIGINT arrived that nothing raised yet."""
    if _pending:
        raise KeyboardInterrupt
