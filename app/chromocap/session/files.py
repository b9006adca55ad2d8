"""Safe file writing and a small TOML writer.

Outputs are written to a temporary name in the destination folder and renamed
over the old file only when complete, so an interrupted or failed write never
destroys existing data.

`tempfile` and `shutil` load only when a file is written: the command line
reads its session and checks its output folder before its camera workers
start, and every module loaded by then delays them.
"""

from __future__ import annotations

import math
import os
import time
import tomllib
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

from chromocap.errors import ChromocapError, OutputError


def _current_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_FILE_MODE = 0o666 & ~_current_umask()


@contextmanager
def atomic_write(path: str | Path, mode: str = "w", newline: str | None = "") -> Iterator[IO[Any]]:
    """Open a temporary file beside `path`; on success rename it to `path`.

    Raises OutputError naming the file when its folder is missing (it is never
    made here: a typo must not create folders) or not writable.
    """
    import tempfile

    path = Path(path)
    if not path.parent.is_dir():
        raise OutputError("the folder does not exist", path.parent)
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as exc:
        raise OutputError(f"cannot write here ({exc.strerror})", path) from None
    tmp = Path(tmp_name)
    try:
        kwargs = {} if "b" in mode else {"encoding": "utf-8", "newline": newline}
        with os.fdopen(fd, mode, **kwargs) as handle:
            yield handle
        # mkstemp makes the file private; give it the mode an ordinary file gets.
        os.chmod(tmp, _FILE_MODE)
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise OutputError(f"cannot write ({exc.strerror})", path) from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write `text` to `path` atomically (see `atomic_write`)."""
    with atomic_write(path, newline="") as handle:
        handle.write(text)


def backup_and_write(path: str | Path, write: Callable[[Path], None]) -> Path | None:
    """Keep a copy of an existing file as `NAME.bak` (numbered if taken), then write.

    `write` is called with `path` and must write it atomically. Returns the
    backup path, or None when there was no file to keep.
    """
    import shutil

    path = Path(path)
    backup = None
    if path.exists():
        backup = path.with_name(path.name + ".bak")
        number = 1
        while backup.exists():
            backup = path.with_name(f"{path.name}.bak{number}")
            number += 1
        try:
            shutil.copy2(path, backup)
        except OSError as exc:
            raise OutputError(f"cannot keep a backup ({exc.strerror})", backup) from None
    write(path)
    return backup


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        escaped = value.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")
        return f'"{escaped}"'
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {type(value).__name__} to TOML")


def _is_table_list(value: Any) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(v, Mapping) for v in value)


def dumps_toml(data: Mapping[str, Any], comments: Mapping[str, str] | None = None) -> str:
    """TOML text for nested mappings of scalars, lists, tables and table lists.

    `comments` maps a table name to a comment line written above it.
    """
    comments = comments or {}
    lines: list[str] = []

    def emit_table(prefix: str, table: Mapping[str, Any], header: str | None) -> None:
        scalars = {k: v for k, v in table.items() if not isinstance(v, Mapping) and not _is_table_list(v)}
        if header is not None:
            if lines:
                lines.append("")
            if prefix in comments:
                lines.append(f"# {comments[prefix]}")
            lines.append(header)
        for key, value in scalars.items():
            lines.append(f"{key} = {_toml_value(value)}")
        for key, value in table.items():
            name = f"{prefix}.{key}" if prefix else key
            if isinstance(value, Mapping):
                emit_table(name, value, f"[{name}]")
            elif _is_table_list(value):
                for item in value:
                    emit_table(name, item, f"[[{name}]]")

    emit_table("", data, None)
    return "\n".join(lines) + "\n"


def check_writable(folder: str | Path) -> None:
    """Raise OutputError unless files can be created in `folder`.

    A missing `folder` is made when its parent exists; a missing parent is an
    error (most likely a typo), so no tree of folders appears by accident.
    """
    folder = Path(folder)
    for place in (folder, *folder.parents):
        if place.exists() and not place.is_dir():
            raise OutputError(f"cannot write here: {place} is a file, not a folder", folder)
    if not folder.parent.is_dir():
        raise OutputError("the folder above it does not exist", folder)
    try:
        folder.mkdir(exist_ok=True)
        probe = folder / f".chromocap-write-test-{os.getpid()}-{time.monotonic_ns()}"
        os.close(os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600))
        probe.unlink()
    except OSError as exc:
        raise OutputError(f"cannot write into this folder ({exc.strerror})", folder) from None


def write_file_set(folder: str | Path, files: Mapping[str, str]) -> list[Path]:
    """Write several text files into `folder` as one set: all new, or all as they were.

    Every file is first written completely into a staging folder inside
    `folder`; only then are the old files moved aside and the new ones moved
    in. If anything fails, the previous files are put back, so a failed run
    never leaves new and old outputs side by side. Files in `folder` that are
    not in `files` are left alone. Returns the paths written.
    """
    import shutil
    import tempfile

    folder = Path(folder)
    check_writable(folder)
    try:
        staging = Path(tempfile.mkdtemp(prefix=".chromocap-new-", dir=folder))
        previous = Path(tempfile.mkdtemp(prefix=".chromocap-old-", dir=folder))
    except OSError as exc:
        raise OutputError(f"cannot write into this folder ({exc.strerror})", folder) from None
    moved_aside: list[str] = []
    placed: list[str] = []
    try:
        for name, text in files.items():
            try:
                write_text_atomic(staging / name, text)
            except OutputError as exc:
                raise OutputError(f"{exc.problem}; the previous outputs were kept", folder / name) from None
        try:
            for name in files:
                if (folder / name).exists():
                    os.replace(folder / name, previous / name)
                    moved_aside.append(name)
                os.replace(staging / name, folder / name)
                placed.append(name)
        except OSError as exc:
            for name in placed:
                (folder / name).unlink(missing_ok=True)
            for name in moved_aside:
                os.replace(previous / name, folder / name)
            raise OutputError(f"cannot write ({exc.strerror}); the previous outputs were kept",
                              folder / name) from None
    finally:
        shutil.rmtree(staging, ignore_errors=True)
        shutil.rmtree(previous, ignore_errors=True)
    return [folder / name for name in files]


def read_toml(path: Path, error: type[ChromocapError]) -> dict[str, Any]:
    """Parse a TOML file; any problem raises `error` naming the file."""
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise error("file not found", path) from None
    except OSError as exc:
        raise error(f"cannot read ({exc.strerror})", path) from None
    except UnicodeDecodeError:
        raise error("not a text file", path) from None
    except tomllib.TOMLDecodeError as exc:
        raise error(f"malformed TOML ({exc})", path) from None
