"""LZF decompression: the codec of PCD's ``DATA binary_compressed`` (pure Python, no dependency).

LZF is a byte-oriented LZ77 variant: a control byte below 32 starts a run of ``ctrl + 1`` literal
bytes; otherwise its top three bits (plus one more byte when they are all set) give a copy length
of ``len + 2`` and the rest, with the next byte, a back-reference distance ``- 1``. The copy may
overlap what it writes, so it runs byte by byte.
"""

from __future__ import annotations


def lzf_decompress(data: bytes, size: int) -> bytes:
    """Decompress LZF (the codec of PCD's ``binary_compressed``) to exactly ``size`` bytes.

    Args:
      data: the compressed bytes.
      size: the uncompressed size stored in the PCD header of the data block.

    Returns:
      The ``size`` decompressed bytes.

    Raises:
      ValueError: corrupt data (a back reference before the start, or the wrong length).

    Example:
      >>> lzf_decompress(bytes([2]) + b"abc" + bytes([0x20, 2]), 6)  # 3 literals, then copy 3 from 3 back
      b'abcabc'
    """
    out = bytearray()
    i, n = 0, len(data)
    while i < n:
        ctrl = data[i]
        i += 1
        if ctrl < 32:  # a run of ctrl + 1 literal bytes
            out += data[i : i + ctrl + 1]
            i += ctrl + 1
            continue
        length = ctrl >> 5
        if length == 7:
            length += data[i]
            i += 1
        ref = len(out) - ((ctrl & 0x1F) << 8) - data[i] - 1
        i += 1
        if ref < 0:
            raise ValueError("corrupt LZF data (reference before the start)")
        for k in range(length + 2):  # byte by byte: the source may overlap what is written
            out.append(out[ref + k])
    if len(out) != size:
        raise ValueError(f"corrupt LZF data ({len(out)} bytes instead of {size})")
    return bytes(out)
