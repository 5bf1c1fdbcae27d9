"""``make demo``: the shipped default scenario end to end.

Prints the clean baseline and the Marrakech annualised milestones against the
in-service references (paper Table cycle_milestones).
"""

from __future__ import annotations

import sys

from .cli import main as cli_main


def main() -> int:
    print('== hpcfoul baseline ==')
    rc = cli_main(['baseline'])
    print('\n== Marrakech (RAK) annualised milestones ==')
    rc = rc or cli_main(['milestones', '--airport', 'RAK', '--annualised'])
    return rc


if __name__ == '__main__':
    sys.exit(main())
