"""Renders the demo session off the GUI thread (the first start takes a few seconds)."""

from __future__ import annotations

import shutil
from pathlib import Path

from PySide6.QtCore import Signal, Slot

from chromocap.errors import ChromocapError
from chromocap.session.demo import DemoSpec, write_demo_session
from chromocap.session.processing import Cancelled
from chromocap.workers.cancellable import CancellableWorker, unexpected


class DemoWorker(CancellableWorker):
    """Emits `progressed(done, total)` then `finished(session_folder)` or `errored(message)`.

    Renders into a scratch folder renamed into place when complete, so an
    interrupted first start never leaves half a demo behind.
    """

    finished = Signal(str)

    def _progress(self, done: int, total: int) -> None:
        if self._stop.is_set():
            raise Cancelled("demo rendering cancelled")
        self.progressed.emit(done, total)

    @Slot(str, int)
    def render(self, folder: str, frames: int) -> None:
        target = Path(folder)
        scratch = target.with_name(target.name + ".partial")
        shutil.rmtree(scratch, ignore_errors=True)
        try:
            write_demo_session(scratch, DemoSpec(frames=frames), self._progress)
            shutil.rmtree(target, ignore_errors=True)
            scratch.rename(target)
        except Cancelled:
            shutil.rmtree(scratch, ignore_errors=True)
        except (ChromocapError, OSError) as exc:
            shutil.rmtree(scratch, ignore_errors=True)
            self.errored.emit(str(exc))
        except Exception as exc:  # noqa: BLE001 (the worker boundary: the window must hear of any failure)
            shutil.rmtree(scratch, ignore_errors=True)
            self.errored.emit(unexpected(exc))
        else:
            self.finished.emit(str(target))
