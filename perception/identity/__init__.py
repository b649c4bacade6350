"""Player identities above tracker ids: track id -> player, so a player's totals never split.

See ``perception.identity.layer``.
"""

from perception.identity.layer import IdentityConfig, IdentityLayer, Observation

__all__ = ["IdentityConfig", "IdentityLayer", "Observation"]
