"""Base of the writers that append as a run goes (TUM, PLY): the file is valid after each write."""

from __future__ import annotations


class StreamingWriter:
    """Holds ``self._fh`` open until :meth:`close`; usable as a context manager."""

    _fh = None

    def close(self) -> None:
        if self._fh is not None and not self._fh.closed:
            self._fh.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
