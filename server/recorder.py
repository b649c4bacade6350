"""The recording format under its server-side name: everything lives in ``perception.io.recording``.

Perception reads recordings too (``courtside stats``), and ``perception`` imports nothing from ``server``,
so the format sits in ``perception/io`` and the server imports it from there.
"""

from perception.io.recording import *  # noqa: F403
from perception.io.recording import __all__  # noqa: F401
