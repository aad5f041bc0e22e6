"""The lock of a bag folder: ``recording.lock``, held (``flock``) by the process writing or repairing the bag.

rosbag2 marks nothing (an ``.active`` suffix is proposed there, and a crash leaves such a mark behind); here the
writer holds an exclusive ``flock`` on ``<bag>/recording.lock`` for its whole life, with its pid in the file. The
kernel drops the lock when the process dies, SIGKILL included, so a lock file nobody holds is a dead recording
(``bag recover`` takes the lock, repairs, removes the file) and a held one a live recording (``bag recover``
refuses). The file also keeps the disk-full reserve: bytes allocated while there is room and freed when a write
fails for lack of it, so the bag can still be closed (summary, ``metadata.yaml``).
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from pathlib import Path

from ballscrew_ros.bag.errors import BagError

LOCK_NAME = "recording.lock"


class BagBusy(BagError):
    """The bag folder is locked by a live process (a recorder still writing it, or a recovery)."""


def holder(folder: Path) -> str | None:
    """What holds the lock of ``folder`` (its pid line), or None if nothing does (no lock file, or a stale one)."""
    path = folder / LOCK_NAME
    try:
        fd = os.open(path, os.O_RDONLY | os.O_CLOEXEC)
    except OSError:
        return None
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        return os.pread(fd, 200, 0).decode(errors="replace").split("\n", 1)[0].strip() or "?"
    finally:
        os.close(fd)
    return None


class BagLock:
    """An exclusive lock on ``folder/recording.lock`` (created if missing), with ``reserve`` bytes allocated in it.

    Raises :class:`BagBusy` if another process holds it, OSError if the file cannot be created or the reserve
    allocated (a full disk before the first byte)."""

    def __init__(self, folder: Path, what: str, reserve: int = 0) -> None:
        self.path = folder / LOCK_NAME
        self._fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        try:
            fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(self._fd)
            busy = holder(folder) or "another process"
            raise BagBusy(f"{folder} is in use ({busy} holds {self.path.name}): stop it first") from None
        try:
            os.ftruncate(self._fd, 0)
            self._head = os.pwrite(self._fd, f"{what} pid {os.getpid()}\n".encode(), 0)
            self.reserved = 0
            self.grow(reserve)
        except OSError:
            self.release()
            raise

    def grow(self, reserve: int) -> None:
        """Make the reserve at least ``reserve`` bytes (OSError if the disk cannot hold them)."""
        if reserve > self.reserved:
            os.posix_fallocate(self._fd, self._head, reserve)
            self.reserved = reserve

    def free_reserve(self) -> None:
        """Give the reserve back to the file system (after a write failed for lack of space)."""
        if self.reserved:
            with contextlib.suppress(OSError):
                os.ftruncate(self._fd, self._head)
            self.reserved = 0

    def release(self, remove: bool = True) -> None:
        """Remove the lock file (while still holding it) and drop the lock."""
        if self._fd < 0:
            return
        if remove:
            with contextlib.suppress(OSError):
                self.path.unlink()
        os.close(self._fd)
        self._fd = -1
