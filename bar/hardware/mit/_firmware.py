"""Entry point of a simulated firmware process: ``python -m bar.hardware.mit._firmware``.

A module of its own so that :mod:`~bar.hardware.mit.sim_process`, which the driver
imports, is not also run as ``__main__``.
"""

import sys

from bar.hardware.mit.sim_process import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
