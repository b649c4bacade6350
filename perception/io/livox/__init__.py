"""Livox wire formats: SDK 1 point packets (``packets``) and control frames (``control``)."""

from perception.io.livox.packets import (
    DATA_TYPE_NAMES,
    POINT_LAYOUT,
    DecodedPoints,
    decode_packet,
    decode_packets,
    encode_packet,
    encode_utc,
    packet_records,
    packet_size,
)

__all__ = ["DATA_TYPE_NAMES", "POINT_LAYOUT", "DecodedPoints", "decode_packet", "decode_packets", "encode_packet",
           "encode_utc", "packet_records", "packet_size"]
