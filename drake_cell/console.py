"""The ``drake-cell`` program's entry point: Ctrl-C answered from the first instant, then the command line.

Importing Drake takes a moment; an interrupt meanwhile ends with one line and exit code 130 (not Python's
traceback) until drake_cell.cli installs its own handler.
"""

import os
import signal
import sys


def _interrupted(signum, frame) -> None:
    sys.stderr.write("drake-cell: interrupted\n")
    sys.stderr.flush()
    os._exit(130)


def run() -> None:
    signal.signal(signal.SIGINT, _interrupted)
    from drake_cell.cli import run as cli_run

    cli_run()
