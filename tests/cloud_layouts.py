"""PointCloud2 clouds in any layout, written and read with ``struct`` (independently of
``los_interfaces_py.conversions`` and of numpy), for the tests of the detections reader."""

from __future__ import annotations

import struct

from builtin_interfaces.msg import Time
from sensor_msgs.msg import PointCloud2, PointField

NS_PER_S = 1_000_000_000
#: struct format and size of every PointField datatype of Jazzy (1..8).
FORMATS = {
    PointField.INT8: "b",
    PointField.UINT8: "B",
    PointField.INT16: "h",
    PointField.UINT16: "H",
    PointField.INT32: "i",
    PointField.UINT32: "I",
    PointField.FLOAT32: "f",
    PointField.FLOAT64: "d",
}
SIZES = {datatype: struct.calcsize(fmt) for datatype, fmt in FORMATS.items()}
FLOATING = (PointField.FLOAT32, PointField.FLOAT64)
INTEGER = (
    PointField.INT8,
    PointField.UINT8,
    PointField.INT16,
    PointField.UINT16,
    PointField.INT32,
    PointField.UINT32,
)
#: The fields the detections reader reads, and the datatypes its contract accepts for each.
READ = {
    "range": FLOATING,
    "bearing": FLOATING,
    "object_id": INTEGER,
    "sensor_x": FLOATING,
    "sensor_y": FLOATING,
}


def integer_range(datatype: int) -> tuple[int, int]:
    bits = 8 * SIZES[datatype]
    signed = FORMATS[datatype].islower()
    return (-(2 ** (bits - 1)), 2 ** (bits - 1) - 1) if signed else (0, 2**bits - 1)


def pack_cloud(
    fields: list[PointField],
    point_step: int,
    points: list[dict[str, object]],
    *,
    height: int = 1,
    row_padding: int = 0,
    big_endian: bool = False,
    filler: bytes = b"\xa5",
    stamp_ns: int = 0,
    frame_id: str = "map",
) -> PointCloud2:
    """A cloud of ``points`` (dicts field name -> value, or a tuple of ``count`` values) in
    ``height`` rows; every byte no field covers (padding in a point, at the end of a row) is
    ``filler``, so a reader that reads padding gets garbage."""
    if height == 0:
        assert not points
        width = 0
    else:
        assert len(points) % height == 0
        width = len(points) // height
    order = ">" if big_endian else "<"
    row_step = width * point_step + row_padding
    data = bytearray((filler * (row_step * height + 1))[: row_step * height])
    for i, point in enumerate(points):
        base = (i // width) * row_step + (i % width) * point_step
        for field in fields:
            if field.name not in point:
                continue
            values = point[field.name]
            values = values if isinstance(values, tuple) else (values,)
            assert len(values) == field.count
            struct.pack_into(
                order + FORMATS[field.datatype] * field.count, data, base + field.offset, *values
            )
    msg = PointCloud2()
    msg.header.stamp = Time(sec=stamp_ns // NS_PER_S, nanosec=stamp_ns % NS_PER_S)
    msg.header.frame_id = frame_id
    msg.height, msg.width = height, width
    msg.fields = list(fields)
    msg.is_bigendian = big_endian
    msg.point_step, msg.row_step = point_step, row_step
    msg.data = bytes(data)
    msg.is_dense = True
    return msg


def cloud_is_readable(msg: PointCloud2) -> bool:
    """The reader's contract, stated independently of its code: every field of a known
    datatype and inside point_step; each read field exactly once, count 1, of an accepted
    datatype, sharing no byte with another read field; rows at least width * point_step
    long; data exactly row_step * height bytes; a stamp not before 0."""
    fields = list(msg.fields)
    if any(
        f.datatype not in SIZES or f.offset + SIZES[f.datatype] * f.count > msg.point_step
        for f in fields
    ):
        return False
    read = [f for f in fields if f.name in READ]
    if sorted(f.name for f in read) != sorted(READ):
        return False
    if any(f.count != 1 or f.datatype not in READ[f.name] for f in read):
        return False
    used = [set(range(f.offset, f.offset + SIZES[f.datatype])) for f in read]
    if sum(map(len, used)) != len(set().union(*used)):
        return False
    return (
        msg.row_step >= msg.width * msg.point_step
        and len(msg.data) == msg.row_step * msg.height
        and msg.header.stamp.sec * NS_PER_S + msg.header.stamp.nanosec >= 0
    )


def read_points(msg: PointCloud2) -> list[dict[str, float | int]]:
    """The read fields of every point of a readable cloud, row by row, with struct (float32
    values widened to Python floats)."""
    order = ">" if msg.is_bigendian else "<"
    data = bytes(msg.data)
    read = {f.name: f for f in msg.fields if f.name in READ}
    points = []
    for row in range(msg.height):
        for column in range(msg.width):
            base = row * msg.row_step + column * msg.point_step
            points.append(
                {
                    name: struct.unpack_from(order + FORMATS[f.datatype], data, base + f.offset)[0]
                    for name, f in read.items()
                }
            )
    return points
