"""``OUT.nc.lock``: one run per output file at a time, so that two runs never write the same parts
or the same file (a second ``mwa run ... --resume`` while one is running is refused)."""

from __future__ import annotations

import json
import os
import socket
from pathlib import Path

from .._errors import InputError


def _alive(pid: int) -> bool:
    """Whether process ``pid`` of this host still runs (this process counts as running)."""
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    try:  # a killed process that its parent has not reaped yet still has a pid
        with open(f"/proc/{pid}/stat", encoding="ascii") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return True


class OutputLock:
    """``OUT.nc.lock`` as a context manager: one run per output at a time. Created atomically
    (O_CREAT | O_EXCL) holding the owner's process id and host name; removed on leaving (errors
    and KeyboardInterrupt included). A lock whose process is gone (on this host) is stale: it is
    taken over (said in ``notes``). Any other lock is a ValueError naming it and its owner."""

    def __init__(self, output: str | os.PathLike):
        self.output = Path(output)
        self.path = self.output.with_name(self.output.name + ".lock")
        self.mine = json.dumps({"pid": os.getpid(), "host": socket.gethostname()})
        self.notes: list[str] = []
        self.held = False
        self.made: list[Path] = []  # the output's folders this lock made, removed again if left empty

    def __enter__(self) -> "OutputLock":
        self.made = [d for d in (self.path.parent, *self.path.parent.parents) if not d.exists()]
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            return self._acquire()
        except BaseException:
            self._remove_made()
            raise

    def _acquire(self) -> "OutputLock":
        for _ in range(3):  # a lock found stale is moved aside, then created again
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                self._take_over_if_stale()
                continue
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                fh.write(self.mine)
                fh.flush()
                os.fsync(fh.fileno())
            self.held = True
            return self
        raise InputError(f"{self.path}: other runs keep taking this lock; one run per output at a time")

    def _take_over_if_stale(self) -> None:
        try:
            text = self.path.read_text(encoding="utf-8")
        except FileNotFoundError:  # released meanwhile: try again
            return
        try:
            owner = json.loads(text)
            pid, host = int(owner["pid"]), str(owner["host"])
        except (ValueError, TypeError, KeyError):
            raise InputError(
                f"{self.path} names no owner (a run killed as it started?): if no run is writing "
                f"{self.output}, delete {self.path}"
            ) from None
        if host != socket.gethostname():
            raise InputError(
                f"{self.path}: {self.output} is being written by process {pid} on {host}: wait for "
                f"that run, or delete {self.path} if it is gone"
            )
        if _alive(pid):
            raise InputError(
                f"{self.path}: {self.output} is being written by process {pid} (one run per output "
                f"at a time): wait for it to finish, or stop it (if {pid} is no mwa run, delete the lock)"
            )
        # stale: moved aside atomically; if what moved is not what was judged stale (another run took
        # the lock over in between), it is put back
        aside = self.path.with_name(f"{self.path.name}.stale-{os.getpid()}")
        try:
            os.replace(self.path, aside)
        except FileNotFoundError:
            return
        if aside.read_text(encoding="utf-8") != text:
            try:
                os.link(aside, self.path)
            except OSError:
                pass
        else:
            self.notes.append(f"{self.path}: took over the stale lock of process {pid} (no longer running)")
        aside.unlink()

    def __exit__(self, *exc) -> bool:
        if self.held:
            try:
                if self.path.read_text(encoding="utf-8") == self.mine:
                    self.path.unlink()
            except FileNotFoundError:
                pass
            self.held = False
        self._remove_made()
        return False

    def _remove_made(self) -> None:
        for folder in self.made:  # deepest first; a folder that holds something stays
            try:
                folder.rmdir()
            except OSError:
                break
