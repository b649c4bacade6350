"""The wire codec under its server-side name: everything lives in ``perception.io.wire``.

Perception reads recordings too, and ``perception`` imports nothing from ``server``, so the codec sits in
``perception/io`` and the server imports it from there (this module keeps ``server.codec`` working).
"""

from perception.io.wire import *  # noqa: F403
from perception.io.wire import __all__, _varint  # noqa: F401
