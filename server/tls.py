"""TLS for the stream: ``wss://`` and ``https://`` straight from the server (``--tls-cert/--tls-key``).

``server_context`` builds the server side from a PEM certificate chain and key; ``client_context``
the client side that trusts a given CA file (a self-signed certificate is its own CA).
"""

from __future__ import annotations

import ssl
from pathlib import Path

from perception.errors import ConfigError, SensorFileError

__all__ = ["server_context", "client_context"]


def _readable(path: str | Path, option: str) -> Path:
    p = Path(path)
    if not p.is_file():
        raise ConfigError(option, f"{p}: no such file")
    return p


def server_context(cert: str | Path, key: str | Path | None = None) -> ssl.SSLContext:
    """A TLS 1.2+ server context from a PEM certificate (chain) and key (None: the key is in ``cert``).

    Raises:
        ConfigError: a file is missing (names the option); SensorFileError: not a usable PEM certificate / key.
    """
    cert_p = _readable(cert, "--tls-cert")
    key_p = _readable(key, "--tls-key") if key is not None else None
    ctx = ssl.SSLContext(ssl.PROTOCOL_TLS_SERVER)
    ctx.minimum_version = ssl.TLSVersion.TLSv1_2
    try:
        ctx.load_cert_chain(cert_p, key_p)
    except ssl.SSLError as exc:
        raise SensorFileError(f"{cert_p}" + (f" / {key_p}" if key_p else ""),
                              f"not a matching PEM certificate and key: {exc.reason or exc}") from None
    return ctx


def client_context(cafile: str | Path | None = None) -> ssl.SSLContext:
    """A client context that verifies the server against ``cafile`` (None: the system's CAs)."""
    ctx = ssl.create_default_context(cafile=str(cafile) if cafile else None)
    ctx.minimum_version = ssl.TLSVersion.TLSv1_2
    return ctx
