"""Worker processes forked straight from this one, each serving the calls sent down its own pipe.

What the command line's camera workers run on. A `ProcessPoolExecutor` would
do the same, but its machinery (multiprocessing's queues, locks and feeder
threads) loads some twenty modules first, a twentieth of a second before the
first video can start decoding; here a pipe to each worker and one back, and
a thread in this process reading the answers, do the work. Only forking is
offered (a process started afresh would need multiprocessing's start-up).

Calls and answers cross as pickles, each preceded by its length. A worker
also hands on messages while a call runs (`WorkerLine.put`), which arrive
here in `ForkedWorkers.messages` in the order each worker sent them.
"""

from __future__ import annotations

import contextlib
import fcntl
import mmap
import os
import pickle
import queue
import select
import signal
import struct
import threading
from collections.abc import Callable
from typing import Any, NoReturn

_LENGTH = struct.Struct("<Q")


_PIPE_BYTES = 1 << 20
"""What each pipe asks to hold (Linux's most by default): a call's arguments or an answer of up to
this much is written at once and read at leisure. In the default 64 kB, the finishing's calls
(half a take's points, each view's outline moments) wrote until their worker had read them, while
the main process's own half of the work waited: on the bench take its writes took 9 ms of the
75 ms of finishing, 3-5 ms in pipes this size."""


def _roomy_pipe() -> tuple[int, int]:
    """os.pipe(), asked to hold `_PIPE_BYTES` (where the system cannot, it keeps its own size)."""
    read_end, write_end = os.pipe()
    with contextlib.suppress(AttributeError, OSError):  # F_SETPIPE_SZ is Linux's
        fcntl.fcntl(write_end, fcntl.F_SETPIPE_SZ, _PIPE_BYTES)
    return read_end, write_end


def _pickled(item: Any) -> bytes:
    return pickle.dumps(item, pickle.HIGHEST_PROTOCOL)


def _write_frame(fd: int, data: bytes) -> None:
    """Send the pickle `data` down pipe `fd`, preceded by its length."""
    view = memoryview(_LENGTH.pack(len(data)) + data)
    while view:
        view = view[os.write(fd, view):]


def _answer(number: int, succeeded: bool, value: Any) -> bytes:
    """The pickled answer to call `number`: its result, or its error. An answer that cannot be sent, or an
    error that would not come back whole in the other process, goes as a RuntimeError that names it."""
    try:
        data = _pickled(("answer", (number, succeeded, value)))
        if not succeeded:
            pickle.loads(data)  # an error class may not rebuild from what it pickles
        return data
    except Exception as error:  # noqa: BLE001 (whatever the answer holds, the caller must hear of it)
        what = f"{type(value).__name__}: {value}" if not succeeded else "the result"
        return _pickled(("answer", (number, False, RuntimeError(f"{what} (cannot be sent back: {error})"))))


def _read_exactly(fd: int, count: int) -> bytes | None:
    parts, left = [], count
    while left:
        part = os.read(fd, min(left, 1 << 20))
        if not part:
            return None
        parts.append(part)
        left -= len(part)
    return b"".join(parts)


def _read_frame(fd: int) -> tuple[bool, Any]:
    """(True, the next item sent down pipe `fd`), or (False, None) once the pipe is closed."""
    head = _read_exactly(fd, _LENGTH.size)
    body = None if head is None else _read_exactly(fd, _LENGTH.unpack(head)[0])
    return (False, None) if body is None else (True, pickle.loads(body))


class SharedFlag:
    """A flag every forked process shares (the `is_set`/`set` of a threading.Event, without waiting)."""

    def __init__(self) -> None:
        self._memory = mmap.mmap(-1, 1)  # anonymous and shared: forked processes see one byte

    def is_set(self) -> bool:
        return self._memory[0] != 0

    def set(self) -> None:
        self._memory[0] = 1


def shared_integers(count: int) -> memoryview:
    """`count` 64-bit integers (zero) that forked processes share; read and written without a lock."""
    return memoryview(mmap.mmap(-1, 8 * count)).cast("q")


class WorkerLine:
    """A worker's way back to the process that forked it, for messages while a call runs
    (the `put` of a queue); `ForkedWorkers.messages` receives them."""

    def __init__(self, fd: int) -> None:
        self._fd = fd

    def put(self, item: Any) -> None:
        _write_frame(self._fd, _pickled(("message", item)))

    def cancel_join_thread(self) -> None:
        """Nothing to do (a multiprocessing queue's, whose feeder thread could hold up an exit)."""


class _Worker:
    """This process's ends of one worker's two pipes, and its calls not yet answered."""

    def __init__(self, pid: int, calls: int, answers: int) -> None:
        self.pid, self.calls, self.answers = pid, calls, answers
        self.waiting: dict[int, Any] = {}  # call number -> its Future
        self.sending = threading.Lock()


def _serve(calls: int, answers: int, initializer: Callable[..., None], initargs: tuple[Any, ...]) -> NoReturn:
    """A forked worker's whole life: run `initializer(WorkerLine, *initargs)`, then each call sent down
    `calls` in turn, its answer sent back up `answers`, until `calls` closes; then leave at once."""
    code = 0
    try:
        initializer(WorkerLine(answers), *initargs)
        while True:
            received, call = _read_frame(calls)
            if not received:
                break
            number, function, args, kwargs = call
            try:
                answer = _answer(number, True, function(*args, **kwargs))
            except BaseException as error:  # noqa: BLE001 (the caller's to handle, as in any pool)
                answer = _answer(number, False, error)
            _write_frame(answers, answer)
    except BaseException:  # noqa: BLE001 (whatever ends the worker, it must not return into the parent's code)
        code = 1
    finally:
        os._exit(code)  # never back into the parent's code, nor its exit handlers


class ForkedWorkers:
    """`count` worker processes forked from this one at once (the caller must run no other thread),
    each running `initializer(line, *initargs)` first, `line` being its `WorkerLine`.

    `submit` sends a call to the worker with the fewest waiting and gives a
    `concurrent.futures.Future`; `messages` receives what workers `put` on
    their lines. A worker that ends unexpectedly breaks its waiting calls
    (BrokenExecutor) and takes no more. As an Executor: `shutdown`, and use
    as a context manager.
    """

    def __init__(self, count: int, initializer: Callable[..., None], initargs: tuple[Any, ...] = ()) -> None:
        self.messages: queue.Queue[Any] = queue.Queue()
        self._workers: list[_Worker] = []
        self._lock = threading.Lock()
        self._numbers = iter(range(1 << 62))
        self._closed = False
        for _ in range(count):
            calls_in, calls_out = _roomy_pipe()
            answers_in, answers_out = _roomy_pipe()
            pid = os.fork()
            if pid == 0:
                # The pipes of the workers forked before this one are theirs and this process's: holding
                # their ends open here would keep those workers from ever seeing their calls end.
                for other in self._workers:
                    os.close(other.calls)
                    os.close(other.answers)
                os.close(calls_out)
                os.close(answers_in)
                _serve(calls_in, answers_out, initializer, initargs)
            os.close(calls_in)
            os.close(answers_out)
            self._workers.append(_Worker(pid, calls_out, answers_in))
        self._processes = {worker.pid: worker for worker in self._workers}  # named as ProcessPoolExecutor's
        # Loaded once the workers are forked: concurrent.futures brings logging along.
        from concurrent.futures import BrokenExecutor, Future

        self._future, self._broken = Future, BrokenExecutor
        self._reader = threading.Thread(target=self._read_answers, name="forked-workers", daemon=True)
        self._reader.start()

    def submit(self, function: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Any:
        """Run function(*args, **kwargs) in a worker; a Future of its result (or its error)."""
        number = next(self._numbers)
        call = _pickled((number, function, args, kwargs))  # what cannot be sent fails here, before any worker waits
        future = self._future()
        future.set_running_or_notify_cancel()  # sent calls cannot be taken back
        with self._lock:
            if self._closed:
                raise RuntimeError("cannot send calls to workers that were shut down")
            alive = [w for w in self._workers if w.calls >= 0]
            if not alive:
                raise self._broken("every worker has ended")
            worker = min(alive, key=lambda w: len(w.waiting))
            worker.waiting[number] = future
        # Where the worker has gone (OSError), the reader breaks its waiting calls.
        with worker.sending, contextlib.suppress(OSError):
            _write_frame(worker.calls, call)
        return future

    def _read_answers(self) -> None:
        """The reader thread: answers to their futures, messages to `messages`, ended workers'
        waiting calls broken; once every worker has ended, their exits collected."""
        open_ = {worker.answers: worker for worker in self._workers}
        while open_:
            ready, _, _ = select.select(list(open_), [], [])
            for fd in ready:
                worker = open_[fd]
                try:
                    received, frame = _read_frame(fd)
                except Exception:  # noqa: BLE001 (a garbled answer: nothing more from that worker can be trusted)
                    received, frame = False, None
                    os.kill(worker.pid, signal.SIGKILL)
                if not received:
                    del open_[fd]
                    os.close(fd)
                    self._end(worker, self._broken("a worker process ended while running a call"))
                    continue
                kind, body = frame
                if kind == "message":
                    self.messages.put(body)
                    continue
                number, succeeded, value = body
                with self._lock:
                    future = worker.waiting.pop(number)
                if succeeded:
                    future.set_result(value)
                else:
                    future.set_exception(value)
        for worker in self._workers:
            with contextlib.suppress(ChildProcessError):
                os.waitpid(worker.pid, 0)

    def _end(self, worker: _Worker, error: BaseException) -> None:
        with self._lock, worker.sending:
            waiting, worker.waiting = worker.waiting, {}
            self._close_calls(worker)
        for future in waiting.values():
            future.set_exception(error)

    def _close_calls(self, worker: _Worker) -> None:
        if worker.calls >= 0:
            os.close(worker.calls)
            worker.calls = -1

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        """Send no more calls; each worker ends once its calls are done (at once where idle).
        With `wait`, return only when every worker has ended."""
        with self._lock:
            self._closed = True
            for worker in self._workers:
                with worker.sending:
                    self._close_calls(worker)
        if wait:
            self._reader.join()
            self._processes = {}

    def __enter__(self) -> ForkedWorkers:
        return self

    def __exit__(self, *exc: object) -> None:
        self.shutdown(wait=True)
