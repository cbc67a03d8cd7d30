"""Messages as numpy records: the C layout Unitree's CRC is computed over, and the CDR bytes DDS carries.

`Layout(LowCmd_)` derives from an IDL struct (`omniclone.unitree.idl`) two byte layouts of the same
fields: the C struct (natural alignment, what the SDK packs to compute its CRC32) and XCDR1
little-endian (what travels on the wire, aligned to the stream). Both are fixed-size for these
messages, so converting one into the other is a single byte permutation, precomputed once:
encoding or decoding a 2 kB `LowState_` takes microseconds instead of the ~1 ms of cyclonedds'
generic Python serialiser, which matters at the 200-500 Hz the robot publishes.

CRC: `crc32_core` is the SDK's CRC-32 (polynomial 0x04C11DB7, initial value 0xFFFFFFFF, no final
xor) over the message's 32-bit little-endian words, MSB first, every word but the last (`crc`).
That is CRC-32/MPEG-2 of the word-wise byte-swapped data, computed here with zlib's CRC-32 on
bit-reversed bytes (same polynomial, reflected), so it runs in C.
"""

from __future__ import annotations

import dataclasses
import typing
import zlib

import cyclonedds.idl as idl
import cyclonedds.idl.types as idl_types
import numpy as np

_PRIMITIVES: dict[str, str] = {
    "uint8": "u1", "int8": "i1", "uint16": "<u2", "int16": "<i2",
    "uint32": "<u4", "int32": "<i4", "float32": "<f4", "float64": "<f8",
}
CDR_LE_HEADER: bytes = b"\x00\x01\x00\x00"  # XCDR1, little-endian, no options
_BIT_REVERSED = bytes(int(f"{b:08b}"[::-1], 2) for b in range(256))


class WireError(ValueError):
    """A received message does not have the expected size or encoding."""


def struct_dtype(cls: type) -> np.dtype:
    """The numpy dtype of an IDL struct in C layout (natural alignment, as the SDK's `struct.pack` formats)."""
    hints = typing.get_type_hints(cls, include_extras=True)
    fields = [(f.name, *_field_dtype(hints[f.name], f"{cls.__name__}.{f.name}")) for f in dataclasses.fields(cls)]
    return np.dtype([(name, dt, shape) if shape else (name, dt) for name, dt, shape in fields], align=True)


def _field_dtype(hint, where: str) -> tuple[np.dtype, tuple[int, ...]]:
    if isinstance(hint, type) and issubclass(hint, idl.IdlStruct):
        return struct_dtype(hint), ()
    args = typing.get_args(hint)
    if len(args) == 2 and isinstance(args[1], str) and args[1] in _PRIMITIVES:
        return np.dtype(_PRIMITIVES[args[1]]), ()
    if len(args) == 2 and isinstance(args[1], idl_types.array):
        element, shape = _field_dtype(args[1].subtype, where)
        return element, (args[1].length, *shape)
    raise TypeError(f"{where}: unsupported IDL member type {hint!r} (fixed-size primitives, arrays and structs only)")


def _primitives(dtype: np.dtype, base: int = 0):
    """(C offset, size) of every primitive value of `dtype`, in declaration (= CDR stream) order."""
    if dtype.names is None:
        if dtype.subdtype is not None:
            element, shape = dtype.subdtype
            for i in range(int(np.prod(shape))):
                yield from _primitives(element, base + i * element.itemsize)
        else:
            yield base, dtype.itemsize
        return
    for name in dtype.names:
        sub, offset = dtype.fields[name][:2]
        yield from _primitives(sub, base + offset)


class Layout:
    """Encode, decode and checksum one fixed-size IDL struct as a numpy record."""

    def __init__(self, cls: type) -> None:
        self.idl_type = cls
        self.dtype = struct_dtype(cls)
        if self.dtype.names[-1] != "crc" or self.dtype.fields["crc"][1] != self.dtype.itemsize - 4:
            raise TypeError(f"{cls.__name__}: the last member must be the uint32 'crc'")
        c_size = self.dtype.itemsize
        c_of_cdr: list[int] = []  # for each CDR byte, the C byte it holds (c_size: a zero pad byte)
        for c_offset, size in _primitives(self.dtype):
            while len(c_of_cdr) % size:
                c_of_cdr.append(c_size)
            c_of_cdr.extend(range(c_offset, c_offset + size))
        self.cdr_size = len(c_of_cdr)
        cdr_of_c = np.full(c_size, self.cdr_size, dtype=np.intp)
        cdr_positions = np.arange(self.cdr_size)
        data = np.asarray(c_of_cdr) < c_size
        cdr_of_c[np.asarray(c_of_cdr)[data]] = cdr_positions[data]
        self._c_of_cdr = np.asarray(c_of_cdr, dtype=np.intp)
        self._cdr_of_c = cdr_of_c
        # C bytes with every padding byte forced to zero (numpy does not copy padding; the SDK packs zeros)
        self._c_clean = np.where(cdr_of_c < self.cdr_size, np.arange(c_size), c_size)
        self.wire_size = len(CDR_LE_HEADER) + self.cdr_size

    def new(self) -> np.ndarray:
        """A zeroed record (a 0-d structured array: `rec["motor_cmd"]["q"]` is a writable (35,) view)."""
        return np.zeros((), dtype=self.dtype)

    def c_bytes(self, record: np.ndarray) -> bytes:
        """The record in C layout with zero padding (what the SDK's CRC packs)."""
        return self._clean(record).tobytes()

    def _clean(self, record: np.ndarray) -> np.ndarray:
        raw = np.frombuffer(np.asarray(record, dtype=self.dtype).tobytes() + b"\x00", dtype=np.uint8)
        return raw[self._c_clean]

    def crc(self, record: np.ndarray) -> int:
        """The SDK's CRC32 of `record` (over its C layout, without the crc field itself)."""
        return crc32_core(self.c_bytes(record)[:-4])

    def seal(self, record: np.ndarray) -> np.ndarray:
        """Set `record["crc"]` to the record's CRC and return it."""
        record["crc"] = self.crc(record)
        return record

    def crc_ok(self, record: np.ndarray) -> bool:
        return int(record["crc"]) == self.crc(record)

    def encode(self, record: np.ndarray) -> bytes:
        """The serialised sample DDS carries: CDR header + XCDR1 little-endian body."""
        c = np.frombuffer(np.asarray(record, dtype=self.dtype).tobytes() + b"\x00", dtype=np.uint8)
        return CDR_LE_HEADER + c[self._c_of_cdr].tobytes()

    def decode(self, data: bytes) -> np.ndarray:
        """A record from serialised bytes (padding to a multiple of 4 allowed); raises WireError."""
        if len(data) < self.wire_size or len(data) > self.wire_size + 3:
            raise WireError(f"{self.idl_type.__name__}: expected {self.wire_size} bytes, got {len(data)}")
        if data[:4] != CDR_LE_HEADER:
            raise WireError(f"{self.idl_type.__name__}: expected XCDR1 little-endian header {CDR_LE_HEADER.hex()}, got {data[:4].hex()}")
        body = np.frombuffer(data, dtype=np.uint8, count=self.cdr_size, offset=4)
        c = np.append(body, np.uint8(0))[self._cdr_of_c]
        return c.view(self.dtype).reshape(())


    def verified(self, data: bytes) -> tuple[np.ndarray | None, str | None]:
        """(record, None) for a well-formed sample with a good CRC, else (None, "bad_size" | "bad_crc")."""
        try:
            record = self.decode(data)
        except WireError:
            return None, "bad_size"
        return (record, None) if self.crc_ok(record) else (None, "bad_crc")


def crc32_core(data: bytes) -> int:
    """Unitree's `crc32_core` over `data` read as little-endian uint32 words (len(data) % 4 == 0)."""
    if len(data) % 4:
        raise ValueError(f"crc32_core: data length {len(data)} is not a multiple of 4")
    msb_first = np.frombuffer(data, dtype="<u4").astype(">u4").tobytes()
    reflected = zlib.crc32(msb_first.translate(_BIT_REVERSED))
    return _reverse32(reflected) ^ 0xFFFFFFFF


def _reverse32(x: int) -> int:
    return int(f"{x:032b}"[::-1], 2)
