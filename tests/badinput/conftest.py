"""The bad-input suite: its helpers module sits beside the tests (importlib import mode needs the path)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
