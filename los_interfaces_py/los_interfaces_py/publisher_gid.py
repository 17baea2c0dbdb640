"""Each message with its publisher's GID, which Jazzy's rclpy does not give.

rclpy 7.1 (Jazzy) passes a subscription callback a MessageInfo of four fields (timestamps and
sequence numbers); the publisher's GID that rmw returns with every message
(``rmw_message_info_t.publisher_gid``) is dropped in its C++ layer. This module takes the
message itself, through rcl's C API (``rcl_take_serialized_message``, via ctypes on the
subscription's rcl handle), so the GID comes with it:

- ``mark(subscription)`` flags an rclpy subscription (with a two-argument callback) to be
  taken this way;
- ``GidExecutor`` is rclpy's SingleThreadedExecutor that takes flagged subscriptions so and
  calls their callback with ``(message, info)``, ``info["publisher_gid"]`` the 16 GID bytes
  (the same bytes as ``TopicEndpointInfo.endpoint_gid``); every other entity as rclpy does.

It overrides the executor's ``_take_subscription`` (rclpy's private API, stable through
Jazzy; ``tests/unit/test_publisher_gid.py`` fails if it moves). An executor that is not a
GidExecutor calls the callback with rclpy's MessageInfo, without ``publisher_gid``.
"""

from __future__ import annotations

import ctypes
from typing import Any

from rclpy.exceptions import InvalidHandle
from rclpy.executors import SingleThreadedExecutor, await_or_execute
from rclpy.serialization import deserialize_message

GID_SIZE = 16  # RMW_GID_STORAGE_SIZE of Jazzy's rmw
PUBLISHER_GID = "publisher_gid"  # the key in the info dict
_MARK = "_los_take_with_gid"
_RCL_RET_OK, _RCL_RET_SUBSCRIPTION_TAKE_FAILED = 0, 401


class _Gid(ctypes.Structure):
    _fields_ = [
        ("implementation_identifier", ctypes.c_char_p),
        ("data", ctypes.c_uint8 * GID_SIZE),
    ]


class _MessageInfo(ctypes.Structure):  # rmw/types.h rmw_message_info_t
    _fields_ = [
        ("source_timestamp", ctypes.c_int64),
        ("received_timestamp", ctypes.c_int64),
        ("publication_sequence_number", ctypes.c_uint64),
        ("reception_sequence_number", ctypes.c_uint64),
        ("publisher_gid", _Gid),
        ("from_intra_process", ctypes.c_bool),
    ]


class _Allocator(ctypes.Structure):  # rcutils_allocator_t
    _fields_ = [
        (name, ctypes.c_void_p)
        for name in ("allocate", "deallocate", "reallocate", "zero_allocate", "state")
    ]


class _Uint8Array(ctypes.Structure):  # rcutils_uint8_array_t = rcl_serialized_message_t
    _fields_ = [
        ("buffer", ctypes.POINTER(ctypes.c_uint8)),
        ("buffer_length", ctypes.c_size_t),
        ("buffer_capacity", ctypes.c_size_t),
        ("allocator", _Allocator),
    ]


class GidTakeError(RuntimeError):
    """rcl refused a take for another reason than "no message"."""


class _Rcl:
    """librcl and librcutils as loaded by rclpy (dlopen returns the loaded libraries)."""

    def __init__(self) -> None:
        rcl, rcutils = ctypes.CDLL("librcl.so"), ctypes.CDLL("librcutils.so")
        rcutils.rcutils_get_default_allocator.restype = _Allocator
        rcutils.rcutils_uint8_array_init.argtypes = [
            ctypes.POINTER(_Uint8Array),
            ctypes.c_size_t,
            ctypes.POINTER(_Allocator),
        ]
        rcutils.rcutils_uint8_array_fini.argtypes = [ctypes.POINTER(_Uint8Array)]
        rcl.rcl_take_serialized_message.argtypes = [
            ctypes.c_void_p,
            ctypes.POINTER(_Uint8Array),
            ctypes.POINTER(_MessageInfo),
            ctypes.c_void_p,
        ]
        self.rcl, self.rcutils = rcl, rcutils


_rcl: _Rcl | None = None


class GidTaker:
    """Takes one subscription's messages as (serialized bytes, info with the GID); one buffer,
    grown by rmw as needed and freed with the taker."""

    def __init__(self, initial_capacity: int = 512) -> None:
        global _rcl
        if _rcl is None:
            _rcl = _Rcl()
        self._lib = _rcl
        self._allocator = _rcl.rcutils.rcutils_get_default_allocator()
        self._buffer = _Uint8Array()
        self._info = _MessageInfo()
        if _rcl.rcutils.rcutils_uint8_array_init(
            ctypes.byref(self._buffer), initial_capacity, ctypes.byref(self._allocator)
        ):
            raise GidTakeError("could not allocate a serialized message buffer")

    def take(self, subscription_pointer: int) -> tuple[bytes, dict[str, Any]] | None:
        """The next message of the rcl subscription at ``subscription_pointer``, or None."""
        info = self._info
        ret = self._lib.rcl.rcl_take_serialized_message(
            subscription_pointer, ctypes.byref(self._buffer), ctypes.byref(info), None
        )
        if ret == _RCL_RET_SUBSCRIPTION_TAKE_FAILED:
            return None
        if ret != _RCL_RET_OK:
            raise GidTakeError(f"rcl_take_serialized_message returned {ret}")
        data = ctypes.string_at(self._buffer.buffer, self._buffer.buffer_length)
        return data, {
            "source_timestamp": info.source_timestamp,
            "received_timestamp": info.received_timestamp,
            "publication_sequence_number": info.publication_sequence_number,
            "reception_sequence_number": info.reception_sequence_number,
            PUBLISHER_GID: bytes(info.publisher_gid.data),
        }

    def __del__(self) -> None:
        lib = getattr(self, "_lib", None)
        if lib is not None:
            lib.rcutils.rcutils_uint8_array_fini(ctypes.byref(self._buffer))


def mark(subscription: Any) -> Any:
    """Have a GidExecutor take ``subscription`` with its publisher's GID; returns it."""
    setattr(subscription, _MARK, GidTaker())
    return subscription


def marked(subscription: Any) -> bool:
    return getattr(subscription, _MARK, None) is not None


class GidExecutor(SingleThreadedExecutor):
    """SingleThreadedExecutor that takes ``mark``-ed subscriptions with the GID (module
    docstring)."""

    def _take_subscription(self, sub: Any) -> Any:
        taker: GidTaker | None = getattr(sub, _MARK, None)
        if taker is None:
            return super()._take_subscription(sub)
        try:
            with sub.handle:
                taken = taker.take(sub.handle.pointer)
        except InvalidHandle:  # destroyed meanwhile, as rclpy's own take
            return None
        if taken is None:
            return None
        data, info = taken
        msg = data if sub.raw else deserialize_message(data, sub.msg_type)

        async def _execute() -> None:
            await await_or_execute(sub.callback, msg, info)

        return _execute
