import numpy as np
import pytest

from perception.io.lzf import LZFError, lzf_compress, lzf_decompress


@pytest.mark.parametrize("data", [b"", b"x", b"abc" * 400, bytes(range(256)) * 40,
                                  np.random.default_rng(0).integers(0, 3, 20000).astype(np.uint8).tobytes(),
                                  np.random.default_rng(1).bytes(5000)])
def test_round_trip(data):
    comp = lzf_compress(data)
    assert lzf_decompress(comp, len(data)) == data


def test_compresses_repetitive_data():
    data = b"courtside " * 1000
    assert len(lzf_compress(data)) < len(data) / 10


def test_hand_made_stream_with_overlapping_reference():
    # literal "ab" (ctrl 1), then a back reference of length 2 + 4 = 6 at offset 2 -> "abababab"
    stream = bytes([1]) + b"ab" + bytes([(4 << 5) | 0, 1])
    assert lzf_decompress(stream, 8) == b"abababab"


def test_bad_streams_raise():
    with pytest.raises(LZFError, match="passes the end"):
        lzf_decompress(bytes([5]) + b"ab", 6)
    with pytest.raises(LZFError, match="before the start"):
        lzf_decompress(bytes([(1 << 5) | 0, 9]), 3)
    with pytest.raises(LZFError, match="announced"):
        lzf_decompress(lzf_compress(b"hello world"), 5)
