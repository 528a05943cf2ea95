"""Length-prefixed frames over a pipe: how the process recorder's parent and child talk
(`cosim.recording.process`, `cosim.recording.child`). A frame is a little-endian u32 length and
that many bytes (a pickle of plain values: str, float, int, bytes, tuples, lists, dicts)."""

from __future__ import annotations

import fcntl
import os
import pickle
import select
import struct
import time

_HEAD = struct.Struct("<I")
F_SETPIPE_SZ = 1031
PIPE_SIZE = 1 << 20
"""The data pipe's buffer [bytes] (Linux's default largest for an unprivileged process): about
twenty steps of roundabout-platoon's recording may wait in it while the child works, so the
loop rarely waits for the child (back-pressure: a full pipe blocks the write)."""


def widen(fd: int, size: int = PIPE_SIZE) -> int:
    """Set the pipe's buffer to `size` bytes if the system lets us; the size it has."""
    try:
        return fcntl.fcntl(fd, F_SETPIPE_SZ, size)
    except OSError:
        return fcntl.fcntl(fd, 1032)  # F_GETPIPE_SZ


def write_frame(fd: int, obj) -> None:
    """One frame of `obj` (pickled); blocks while the pipe is full.

    :raises BrokenPipeError: nobody reads the pipe any more (the child has gone)
    """
    data = pickle.dumps(obj, protocol=5)
    parts = [_HEAD.pack(len(data)), data]
    n = os.writev(fd, parts)
    total = 4 + len(data)
    while n < total:  # a signal cut the write short
        rest = (parts[0] + parts[1])[n:]
        n += os.write(fd, rest)


def read_frame(f):
    """The next frame's object from the binary file `f`; None at the end of the pipe."""
    head = f.read(4)
    if len(head) < 4:
        return None
    (n,) = _HEAD.unpack(head)
    data = f.read(n)
    if len(data) < n:
        return None
    return pickle.loads(data)


def read_frame_fd(fd: int, timeout: float):
    """The next frame's object from the raw descriptor `fd`, waiting at most `timeout` [s];
    None at the end of the pipe or when the time is up."""
    end = time.monotonic() + timeout
    buf = b""
    need = 4
    size = None
    while True:
        while len(buf) < need:
            left = end - time.monotonic()
            if left <= 0.0 or not select.select([fd], [], [], left)[0]:
                return None
            chunk = os.read(fd, need - len(buf))
            if not chunk:
                return None
            buf += chunk
        if size is None:
            (size,) = _HEAD.unpack(buf[:4])
            need = 4 + size
            continue
        return pickle.loads(buf[4:need])
