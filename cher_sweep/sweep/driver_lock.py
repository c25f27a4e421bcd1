"""One driver per sweep folder: a lock taken before anything is deleted or written, held for the
driver's life.

Local storage (a path, or a file:// URI): an OS lock (``fcntl.flock``) on ``<sweep>/.driver.lock``;
the OS drops it when the driver dies, even by ``kill -9``, so it is never stale. The file names
the holder (host, PID, start time) for the refusal message and is left in place: deleting a
flock'ed file would let two drivers lock two different files of one name.

URI storage (s3://, gs://, ...): an object ``<sweep>/.driver.lock`` holding the same, written
with a random token and read back (object stores offer pyarrow no create-if-absent, so a race
between two drivers starting within the same request is narrowed, not closed) and deleted when
the driver ends. A driver killed outright leaves it behind: the refusal says so and names the
object to delete.

No Ray: a second driver is refused before Ray starts.
"""

from __future__ import annotations

import errno
import json
import os
import secrets
import socket
import stat
import time
from typing import Any

from ..layout import LOCK_FILE
from .storage import _fs



class LockHeld(Exception):
    """Another driver holds the sweep folder's lock."""


class LockRefused(LockHeld):
    """The lock's path is a link (or not a plain file): it is neither written through nor taken."""


def _holder() -> dict[str, Any]:
    return {"host": socket.gethostname(), "pid": os.getpid(), "since": time.strftime("%Y-%m-%dT%H:%M:%S%z")}


def _describe(text: str) -> str:
    try:
        h = json.loads(text)
        return f"host {h['host']}, PID {h['pid']}, since {h['since']}"
    except (ValueError, KeyError, TypeError):
        return "a driver that did not say who it is"


class DriverLock:
    """The lock of one sweep folder; ``release()`` (or leaving a ``with`` block) gives it up."""

    def __init__(self, exp: str):
        self.exp = exp
        self._fs, path = _fs(exp)
        self._path = f"{path.rstrip('/')}/{LOCK_FILE}"
        self._local = self._fs.type_name == "local"
        self._fd: int | None = None
        self._token: str | None = None

    def acquire(self) -> DriverLock:
        if self._local:
            self._acquire_local()
        else:
            self._acquire_object()
        return self

    def _acquire_local(self) -> None:
        import fcntl  # noqa: PLC0415  (POSIX; Ray itself needs Linux or macOS)
        os.makedirs(os.path.dirname(self._path), exist_ok=True)
        try:
            # O_NOFOLLOW: a lock that is a symbolic link is refused, never written through (the write below
            # truncates the file it opens); a hard link shares its inode with a file elsewhere: refused too.
            fd = os.open(self._path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o644)
        except OSError as e:
            if e.errno != errno.ELOOP:
                raise
            raise LockRefused(f"{self._path} is a symbolic link; a sweep's lock is a plain file it owns: remove "
                              "the link and run again") from None
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode) or st.st_nlink > 1:
            os.close(fd)
            raise LockRefused(f"{self._path} is {'not a plain file' if not stat.S_ISREG(st.st_mode) else 'a hard link'}"
                              "; a sweep's lock is a plain file it owns: remove it and run again")
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.read(fd, 4096).decode(errors="replace")
            os.close(fd)
            raise LockHeld(f"{self.exp} is in use by another driver ({_describe(holder)}); wait for it to "
                           "end or stop it, then run again") from None
        os.ftruncate(fd, 0)
        os.write(fd, json.dumps(_holder()).encode())
        self._fd = fd

    def _read_object(self) -> str | None:
        import pyarrow.fs as pafs  # noqa: PLC0415
        if self._fs.get_file_info(self._path).type != pafs.FileType.File:
            return None
        with self._fs.open_input_stream(self._path) as f:
            return f.read().decode(errors="replace")

    def _refuse_object(self, text: str) -> LockHeld:
        return LockHeld(f"{self.exp} is in use by another driver ({_describe(text)}); if that driver is no "
                        f"longer running, delete {self.exp}/{LOCK_FILE} and run again")

    def _acquire_object(self) -> None:
        held = self._read_object()
        if held is not None:
            raise self._refuse_object(held)
        token = secrets.token_hex(16)
        self._fs.create_dir(self._path.rsplit("/", 1)[0], recursive=True)
        with self._fs.open_output_stream(self._path) as f:
            f.write(json.dumps({**_holder(), "token": token}).encode())
        back = self._read_object() or ""
        try:
            ours = json.loads(back).get("token") == token
        except (ValueError, AttributeError):
            ours = False
        if not ours:  # another driver wrote its lock over ours at the same moment: it goes first
            raise self._refuse_object(back)
        self._token = token

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)  # closing the descriptor drops the flock
            self._fd = None
        if self._token is not None:
            try:
                back = self._read_object() or ""
                if json.loads(back).get("token") == self._token:
                    self._fs.delete_file(self._path)
            except (OSError, ValueError, AttributeError):
                pass  # the lock object is gone or unreadable: nothing of ours to delete
            self._token = None

    def __enter__(self) -> DriverLock:
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def acquire(exp: str) -> DriverLock:
    """Take ``exp``'s lock (creating the folder if needed) or raise LockHeld naming the holder."""
    return DriverLock(exp).acquire()
