"""Benchmark of the paper scenario (same as ``fuzzyslip bench``); run from the repository root.

python benchmarks/bench.py [--json] [--repeats N] [--no-reference]
"""

import sys

from fuzzyslip.bench import main

sys.exit(main())
