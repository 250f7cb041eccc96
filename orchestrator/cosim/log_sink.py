"""The file a log is written to, as the Foxglove SDK's MCAP writer sees it.

The SDK writes through a file object (``write``, ``seek``, ``flush``). Its ``Channel.log`` does
not raise when a write fails (a full disk, a file size limit): it prints a line for that message
and for every one after it, and fails only at the next flush. :class:`LogSink` keeps the first
failure instead and drops the bytes after it, so that the logger stops the run at its next
point with that failure named (:meth:`~fuzzyslip.cosim.mcap_log.McapLogger.observe`), and the
file holds every byte written before it: the log is read as far as it is intact
(:mod:`~fuzzyslip.cosim.log_file`).
"""

from __future__ import annotations

from pathlib import Path


class LogSink:
    """``path`` opened for writing (replaced if it exists: the caller decided that)."""

    def __init__(self, path: Path):
        self._file = open(path, "wb")  # noqa: SIM115 (closed by close(), after the SDK's writer)
        self.error: OSError | None = None
        self._position = 0  # after a failure: where the writer believes it is (it checks)

    def write(self, data) -> int:
        if self.error is None:
            try:
                return self._file.write(data)
            except OSError as exc:
                self._failed(exc)
        self._position += len(data)  # dropped: the run stops at its next point, naming self.error
        return len(data)

    def seek(self, offset: int, whence: int = 0) -> int:
        if self.error is None:
            try:
                return self._file.seek(offset, whence)
            except OSError as exc:
                self._failed(exc)
        self._position = offset + (self._position if whence == 1 else 0)  # no SEEK_END after a failure
        return self._position

    def flush(self) -> None:
        if self.error is None:
            try:
                self._file.flush()
            except OSError as exc:
                self._failed(exc)

    def close(self) -> None:
        try:
            self._file.close()
        except OSError as exc:  # the buffer's last bytes could not be written
            self.error = self.error or exc

    def _failed(self, exc: OSError) -> None:
        self.error = exc
        try:
            self._position = self._file.tell()  # the buffered position: the bytes given so far
        except OSError:
            pass
