"""LZF (liblzf) compression in pure Python, as used by PCD's ``binary_compressed`` data.

The format is a stream of chunks, each starting with a control byte ``c``:

- ``c < 32``: a literal run; the next ``c + 1`` bytes are copied to the output;
- otherwise a back reference: ``length = c >> 5`` (when 7, add the next byte), then
  ``offset = ((c & 0x1f) << 8) + next byte + 1``; copy ``length + 2`` bytes starting ``offset`` bytes
  back in the output (the copy may overlap what it writes).

No LZF library is installed here, so this is a small reference implementation: decompression uses slice
copies and runs at a few MB/s; compression is a simple greedy hash matcher meant for tests and small files.
"""

from __future__ import annotations

__all__ = ["lzf_decompress", "lzf_compress", "LZFError"]


class LZFError(ValueError):
    """The compressed stream is malformed (the caller turns it into a SensorFileError)."""


def lzf_decompress(data: bytes, expected_size: int) -> bytes:
    """Decompress an LZF stream.

    Args:
        data: the compressed bytes.
        expected_size: the uncompressed size announced by the container.

    Returns:
        The uncompressed bytes (exactly ``expected_size`` long).

    Raises:
        LZFError: a back reference points before the start, the stream ends inside a chunk, or the
            output size differs from ``expected_size``.
    """
    src = memoryview(data)
    n = len(src)
    out = bytearray()
    i = 0
    while i < n:
        ctrl = src[i]
        i += 1
        if ctrl < 32:
            run = ctrl + 1
            if i + run > n:
                raise LZFError(f"literal run of {run} bytes at offset {i - 1} passes the end of the data")
            out += src[i:i + run]
            i += run
            continue
        length = ctrl >> 5
        if length == 7:
            if i >= n:
                raise LZFError("stream ends inside a back reference")
            length += src[i]
            i += 1
        if i >= n:
            raise LZFError("stream ends inside a back reference")
        offset = ((ctrl & 0x1F) << 8) + src[i] + 1
        i += 1
        length += 2
        start = len(out) - offset
        if start < 0:
            raise LZFError(f"back reference {offset} bytes before the start of the output")
        if offset >= length:
            out += out[start:start + length]
        else:  # overlapping copy: repeat the period
            chunk = out[start:]
            reps = length // offset + 1
            out += (chunk * reps)[:length]
        if len(out) > expected_size:
            raise LZFError(f"output exceeds the announced {expected_size} bytes")
    if len(out) != expected_size:
        raise LZFError(f"decompressed to {len(out)} bytes, header announced {expected_size}")
    return bytes(out)


def lzf_compress(data: bytes) -> bytes:
    """Compress bytes to an LZF stream (greedy matcher on 3-byte hashes; a valid liblzf stream).

    Args:
        data: bytes to compress.

    Returns:
        The compressed stream (decompressible by ``lzf_decompress`` and liblzf).
    """
    data = bytes(data)
    n = len(data)
    out = bytearray()
    table: dict[bytes, int] = {}
    lit_start = 0
    i = 0

    def flush_literals(end: int) -> None:
        s = lit_start
        while s < end:
            run = min(32, end - s)
            out.append(run - 1)
            out.extend(data[s:s + run])
            s += run

    max_off = 8192
    max_len = 264  # 7 + 255 + 2
    while i + 2 < n:
        key = data[i:i + 3]
        cand = table.get(key)
        table[key] = i
        if cand is not None and i - cand <= max_off:
            length = 3
            limit = min(max_len, n - i)
            while length < limit and data[cand + length] == data[i + length]:
                length += 1
            flush_literals(i)
            off = i - cand - 1
            ln = length - 2
            if ln < 7:
                out.append((ln << 5) | (off >> 8))
            else:
                out.append((7 << 5) | (off >> 8))
                out.append(ln - 7)
            out.append(off & 0xFF)
            i += length
            lit_start = i
        else:
            i += 1
    flush_literals(n)
    return bytes(out)
