"""The paper's Section 3.2: energy-optimal timing with non-regenerative SCARA drives.

Each drive burns its own braking energy (E = integral of max(P_j, 0)). Sweeps T from
7 s down to 2 s for the robot alone and the redundant cell, finds each one's
energy-optimal cycle time, and writes results/<preset>/non_regen/ (Figs. 7-10).
Usage: python optimizations/non_regen.py [PRESET] [-o results].
"""

import sys

from _case import main

if __name__ == "__main__":
    sys.exit(main("non_regen", __doc__.splitlines()[0]))
