"""The forked worker processes the command line's camera workers run on."""

from __future__ import annotations

import os
import pickle
import signal
import sys
import time
from concurrent.futures import BrokenExecutor

import pytest

from chromocap.errors import VideoError
from chromocap.session.forked import ForkedWorkers, SharedFlag, shared_integers

_line = None


def _keep_line(line, flag, numbers) -> None:
    global _line
    _line = (line, flag, numbers)


def _say_then_add(words, a, b):
    for word in words:
        _line[0].put(word)
    return a + b


def _fail(path):
    raise VideoError("cannot be decoded", path)


def _mark(index):
    """Set the shared flag and number `index` from inside a worker; the worker's process id."""
    _line[1].set()
    _line[2][index] = index + 40
    return os.getpid()


class _OddError(Exception):
    """An error that pickles but cannot be rebuilt from its pickle (its class wants two arguments)."""

    def __init__(self, what, where):
        super().__init__(f"{what} at {where}")


def _fail_oddly():
    raise _OddError("trouble", "frame 3")


def _sleep(seconds):
    time.sleep(seconds)
    return seconds


def test_calls_answers_errors_and_messages_cross_in_order():
    flag, numbers = SharedFlag(), shared_integers(3)
    with ForkedWorkers(2, _keep_line, (flag, numbers)) as workers:
        assert workers.submit(_say_then_add, ["a", "b", "c"], 2, 3).result(timeout=30) == 5
        assert [workers.messages.get(timeout=5) for _ in range(3)] == ["a", "b", "c"]
        with pytest.raises(VideoError, match="cannot be decoded"):
            workers.submit(_fail, "cam1.avi").result(timeout=30)
        pid = workers.submit(_mark, 2).result(timeout=30)
        assert pid != os.getpid() and pid in workers._processes
        assert flag.is_set() and list(numbers) == [0, 0, 42]  # seen here, set there
        with pytest.raises(RuntimeError, match="_OddError: trouble at frame 3"):
            workers.submit(_fail_oddly).result(timeout=30)  # said, not a hang
        with pytest.raises((AttributeError, pickle.PicklingError)):  # a call that cannot be sent fails at once
            workers.submit(lambda: 1)
        big = bytes(5 * 2**20)  # more than a pipe holds, both ways
        assert workers.submit(_say_then_add, [], big, b"!").result(timeout=30) == big + b"!"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="pipes are made roomier on Linux only")
def test_a_call_is_handed_over_while_its_worker_is_still_busy():
    # The finishing sends half a take's points to a spare worker, then works on the other half: the sending
    # must not wait for the worker to read them.
    with ForkedWorkers(1, _keep_line, (SharedFlag(), shared_integers(1))) as workers:
        busy = workers.submit(_sleep, 2.0)
        started = time.monotonic()
        handed = workers.submit(_say_then_add, [], bytes(700_000), b"!")
        assert time.monotonic() - started < 1.0  # not the two seconds until the worker reads
        assert busy.result(timeout=30) == 2.0 and len(handed.result(timeout=30)) == 700_001


def test_a_worker_that_dies_breaks_its_call_and_the_others_go_on():
    with ForkedWorkers(2, _keep_line, (SharedFlag(), shared_integers(1))) as workers:
        slow = workers.submit(_sleep, 30)
        other = workers.submit(_sleep, 0.1)
        victim = next(pid for pid in workers._processes)
        os.kill(victim, signal.SIGKILL)
        broken = [f for f in (slow, other) if f.exception(timeout=30) is not None]
        assert len(broken) == 1 and isinstance(broken[0].exception(), BrokenExecutor)
        assert workers.submit(_sleep, 0.0).result(timeout=30) == 0.0  # the survivor takes the next call


def test_shutting_down_ends_every_worker():
    workers = ForkedWorkers(3, _keep_line, (SharedFlag(), shared_integers(1)))
    pids = list(workers._processes)
    assert workers.submit(_sleep, 0.2).result(timeout=30) == 0.2
    started = time.monotonic()
    workers.shutdown(wait=True)
    assert time.monotonic() - started < 10  # no worker held another's pipe open
    for pid in pids:
        with pytest.raises(ChildProcessError):
            os.waitpid(pid, os.WNOHANG)  # already collected
    with pytest.raises(RuntimeError):
        workers.submit(_sleep, 0)
