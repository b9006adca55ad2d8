"""What every long-running worker shares: progress, errors, and a stop flag."""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from typing import TypeVar

from PySide6.QtCore import QObject, Signal

from chromocap.errors import ChromocapError
from chromocap.session.processing import Cancelled

Result = TypeVar("Result")

log = logging.getLogger(__name__)


def unexpected(exc: BaseException) -> str:
    """The one line a user sees for an exception no one expected; the traceback goes to the log."""
    log.error("unexpected error in a worker", exc_info=exc)
    return f"unexpected error: {type(exc).__name__}: {exc}"


class CancellableWorker(QObject):
    """A worker whose job can be stopped from any thread.

    Emits `progressed(done, total)` while working and `errored(message)` on a
    user-facing error; subclasses add their own finished signals.
    """

    progressed = Signal(int, int)
    errored = Signal(str)

    def __init__(self) -> None:
        super().__init__()
        self._stop = threading.Event()

    def cancel(self) -> None:
        """Ask a running or queued job to stop (safe from any thread)."""
        self._stop.set()

    def reset(self) -> None:
        """Clear an earlier cancel; call before queueing a new job."""
        self._stop.clear()

    def guarded(self, job: Callable[[], Result], done: Callable[[Result], None],
                cancelled: Callable[[], None] | None = None) -> None:
        """Run `job` at the worker boundary: its result goes to `done`; a cancel to `cancelled`;
        a user-facing error, or any other exception, to `errored` as one line (never out of the slot)."""
        try:
            value = job()
        except Cancelled:
            if cancelled is not None:
                cancelled()
        except ChromocapError as exc:
            self.errored.emit(str(exc))
        except Exception as exc:  # noqa: BLE001 (the worker boundary: the window must hear of any failure)
            self.errored.emit(unexpected(exc))
        else:
            done(value)
