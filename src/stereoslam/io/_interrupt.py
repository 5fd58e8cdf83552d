"""The stop flag behind :mod:`stereoslam.io.commit`, apart so that the CLI installs the signal
handlers before it imports anything else (this module needs only ``signal`` and ``threading``)."""

from __future__ import annotations

import os
import signal
import threading

_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class _State:
    """The process's stop flag; :class:`stereoslam.io.commit.RunFolder` keeps ``folders``."""

    signum: int | None = None  # the first signal of the current run (or of start-up)
    frames = 0  # frames committed by the latest commit: the CLI's "interrupted after N frames"
    installed = False  # the CLI's handlers, for the whole process
    folders: list = []  # the RunFolders held, innermost last


_state = _State()


#: seconds after which a signal that landed in the import machinery is delivered again
REDELIVER_S = 0.02


def _handler(signum, frame) -> None:
    if _state.signum is not None:
        return  # already stopping: the files are being finished, or the process is ending
    if not _state.folders and frame is not None and frame.f_code.co_filename.startswith("<frozen "):
        # start-up, interrupted inside the import machinery: an exception raised here can land
        # in one of its callbacks (a module lock's weakref callback), where Python only prints
        # "Exception ignored in ..." with a traceback and drops it. Deliver the signal again
        # shortly, when the interpreter is back in ordinary code.
        threading.Timer(REDELIVER_S, os.kill, (os.getpid(), signum)).start()
        return
    _state.signum = signum
    if not _state.folders:
        raise KeyboardInterrupt
    # a run holds a folder: its frame loop stops at the next boundary


def install_signal_handlers():
    """Route SIGINT and SIGTERM through the stop flag, and forget an earlier run's signal.

    The CLI calls it first thing (``stereoslam.cli.main.main``); a no-op outside the main thread.

    Returns
    -------
    callable
        ``restore()`` puts the previous handlers back (for in-process callers of the CLI).
    """
    _state.signum, _state.frames = None, 0
    if threading.current_thread() is not threading.main_thread():
        return lambda: None
    previous = [signal.signal(s, _handler) for s in _SIGNALS]
    _state.installed = True

    def restore() -> None:
        for s, h in zip(_SIGNALS, previous, strict=True):
            signal.signal(s, h)
        _state.installed = False

    return restore


def stop_requested() -> bool:
    """Whether SIGINT or SIGTERM arrived during the current run: stop at this frame boundary.

    Returns
    -------
    bool
    """
    return _state.signum is not None


def interrupted() -> tuple[int | None, int]:
    """The signal that stopped the latest run, and the frames it committed.

    Returns
    -------
    signum : int or None
        ``signal.SIGINT``, ``signal.SIGTERM`` or ``None`` when no signal arrived.
    frames : int
        Frames committed by the latest commit of any run folder.
    """
    return _state.signum, _state.frames
