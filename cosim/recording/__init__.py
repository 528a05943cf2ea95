"""A run as Foxglove sees it: the MCAP recording (`run.mcap`), the live WebSocket view and the
topics they share (docs/recording.md)."""

from .errors import LiveServerError, RecordingError, ReplayError
from .live import LiveServer, parse_address
from .process import ProcessRecorder
from .writer import RunRecorder

MCAP_NAME = "run.mcap"
"""The recording's file name in a run directory."""

__all__ = [
    "MCAP_NAME",
    "LiveServer",
    "LiveServerError",
    "ProcessRecorder",
    "RecordingError",
    "ReplayError",
    "RunRecorder",
    "parse_address",
]
