"""The paper's Section 3.1: energy-optimal timing with regenerative drives.

Sweeps T from 7 s down to 2 s for the robot alone and for the redundant cell (via
timing `paper`), finds each one's energy-optimal cycle time, and writes sweep.csv,
the two optimum JSONs, the figures of Figs. 2-6 and the animation into
results/<preset>/regen/. Usage: python optimizations/regen.py [PRESET] [-o results].
"""

import sys

from _case import main

if __name__ == "__main__":
    sys.exit(main("regen", __doc__.splitlines()[0]))
