"""tests/identify/ imports its simulated experiments (experiments.py) by name."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
