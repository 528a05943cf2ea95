"""Typed errors of the recording, the live view and the replay (library code raises these; only
the CLI prints them)."""

from __future__ import annotations

from ..errors import CosimError


class RecordingError(CosimError):
    """The recording cannot be opened (an unwritable path, the SDK missing)."""


class LiveServerError(RecordingError):
    """The live Foxglove server cannot start: a malformed HOST:PORT or a port in use."""


class ReplayError(CosimError):
    """A run directory without a recording (run.mcap), or a recording that cannot be read."""
