"""Files named on the command line: read bounded where they enter, written without trusting
what is already in the way.

Only a regular file is read (``/dev/zero``, a FIFO or a directory is refused before a byte is
read), and at most ``max_bytes`` of it: a file that is larger, or grows past the bound while it
is read, is refused. Opening does not block on a FIFO. Errors are one line naming the path.

A file is written into a new file of its own (``O_CREAT | O_EXCL | O_NOFOLLOW``, its mode as
the umask allows) in the same directory and then renamed over the name, so nothing already
there is ever opened: a symlink planted in a shared directory is not followed, a FIFO does not
block, a hard link to someone's file is not written through. A symlink, FIFO, device or
directory in the way is refused in one line rather than replaced, and so is a path through a
symlink that another user planted in a shared sticky directory (``refuse_planted_links``).
"""

from __future__ import annotations

import os
import secrets
import stat
from pathlib import Path


class InputFileError(ValueError):
    """A file that cannot be read as asked: names the path and the reason."""


class OutputFileError(ValueError):
    """A file that cannot be written as asked: names the path and the reason."""


class InTheWay(OutputFileError):
    """Something other than a regular file (a symlink, a FIFO, a device) has the name."""


def read_bytes(path: str | Path, *, max_bytes: int) -> bytes:
    """The bytes of the regular file ``path``, at most ``max_bytes`` of them."""
    shown = _shown(path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    except OSError as error:
        raise InputFileError(f"cannot read {shown}: {error.strerror}") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise InputFileError(f"cannot read {shown}: not a regular file")
        if info.st_size > max_bytes:
            has, allowed = _size(info.st_size), _size(max_bytes)
            if has == allowed:  # too close to tell apart rounded
                has, allowed = f"{info.st_size} bytes", f"{max_bytes} bytes"
            raise InputFileError(f"cannot read {shown}: it has {has}, more than the {allowed}"
                                 f" allowed")
        chunks, total = [], 0
        while total <= max_bytes:
            chunk = os.read(fd, min(max_bytes + 1 - total, 2**20))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
    except OSError as error:
        raise InputFileError(f"cannot read {shown}: {error.strerror}") from None
    finally:
        os.close(fd)
    data = b"".join(chunks)
    if len(data) > max_bytes:
        raise InputFileError(f"cannot read {shown}: it has more than the {_size(max_bytes)}"
                             f" allowed")
    return data


def read_text(path: str | Path, *, max_bytes: int) -> str:
    """The text of the regular file ``path`` (UTF-8), at most ``max_bytes`` bytes of it."""
    data = read_bytes(path, max_bytes=max_bytes)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as error:
        line = data.count(b"\n", 0, error.start) + 1
        raise InputFileError(f"cannot read {_shown(path)}: line {line} is not UTF-8 (byte"
                             f" {error.start})") from None


class OutputDirectory:
    """A directory the command writes files into, opened once (so that every file lands in the
    same directory even if its path is changed meanwhile); made with its parents if missing."""

    def __init__(self, path: str | Path, *, create: bool = True):
        self.path = Path(path)
        refuse_planted_links(self.path)
        if create:
            try:
                self.path.mkdir(parents=True, exist_ok=True)
            except OSError as error:
                raise OutputFileError(f"cannot create {_shown(path)}: "
                                      f"{error.strerror or error}") from None
        try:
            self.fd = os.open(self.path, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
        except OSError as error:
            raise OutputFileError(f"cannot write into {_shown(path)}: "
                                  f"{error.strerror}") from None

    def __enter__(self) -> OutputDirectory:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        if self.fd >= 0:
            os.close(self.fd)
            self.fd = -1

    def names(self) -> list[str]:
        """The names in the directory."""
        return os.listdir(self.fd)

    def write(self, name: str, data: bytes | str, *, mode: int = 0o666) -> Path:
        """Write ``data`` as the file ``name`` of this directory (a plain name); its path."""
        with self.open(name, mode=mode) as handle:
            handle.write(data.encode() if isinstance(data, str) else data)
        return self.path / name

    def open(self, name: str, *, mode: int = 0o666) -> _NewFile:
        """A binary file to write ``name`` through: it takes the name on a clean ``close``
        (the ``with`` block ending without an exception) and is removed otherwise."""
        if not name or "/" in name or name in (".", ".."):
            raise OutputFileError(f"cannot write {_shown(name)}: not a plain file name")
        self.check_in_the_way(name)
        for _ in range(100):
            temporary = f".{name[:100]}.{secrets.token_hex(6)}"
            try:
                fd = os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW
                             | os.O_CLOEXEC, mode, dir_fd=self.fd)
                break
            except FileExistsError:
                continue
            except OSError as error:
                raise OutputFileError(f"cannot write {_shown(self.path / name)}: "
                                      f"{error.strerror}") from None
        else:
            raise OutputFileError(f"cannot write {_shown(self.path / name)}: no free name")
        return _NewFile(self, fd, temporary, name)

    def check_in_the_way(self, *names: str) -> None:
        """Raise InTheWay if any of ``names`` is there as anything but a regular file."""
        for name in names:
            self._check(name)

    def _check(self, name: str) -> None:
        try:
            info = os.stat(name, dir_fd=self.fd, follow_symlinks=False)
        except FileNotFoundError:
            return
        except OSError as error:
            raise OutputFileError(f"cannot write {_shown(self.path / name)}: "
                                  f"{error.strerror}") from None
        if not stat.S_ISREG(info.st_mode):
            raise InTheWay(f"cannot write {_shown(self.path / name)}: "
                                  f"{_kind(info.st_mode)} is in the way (only a regular file is"
                                  f" replaced)")


class _NewFile:
    """A file being written under a temporary name; renamed over its name when closed cleanly."""

    def __init__(self, directory: OutputDirectory, fd: int, temporary: str, name: str):
        self.directory, self.temporary, self.name = directory, temporary, name
        self.file = os.fdopen(fd, "wb")

    def write(self, data: bytes) -> int:
        return self.file.write(data)

    def __enter__(self) -> _NewFile:
        return self

    def __exit__(self, kind, _value, _traceback) -> None:
        dir_fd = self.directory.fd
        try:
            self.file.close()
            if kind is None:
                self.directory.check_in_the_way(self.name)  # (planted meanwhile)
                os.replace(self.temporary, self.name, src_dir_fd=dir_fd, dst_dir_fd=dir_fd)
                return
        except OSError as error:
            self._remove()
            raise OutputFileError(f"cannot write {_shown(self.directory.path / self.name)}: "
                                  f"{error.strerror}") from None
        except BaseException:
            self._remove()
            raise
        self._remove()

    def _remove(self) -> None:
        try:
            os.unlink(self.temporary, dir_fd=self.directory.fd)
        except OSError:
            pass


def refuse_planted_links(path: Path) -> None:
    """Refuse a path through a symlink that another user put in a shared sticky directory (such
    as /tmp), as the kernel's ``protected_symlinks`` does where it is on (it is off on some
    systems): a planted ``/tmp/out -> ~victim/docs`` would have the files written among the
    victim's. A symlink of one's own, or of the directory's owner, is followed."""
    for prefix in [*reversed(path.parents), path]:
        if str(prefix) in (".", "/", ""):
            continue
        try:
            link = os.lstat(prefix)
            if not stat.S_ISLNK(link.st_mode):
                continue
            parent = os.stat(prefix.parent)
        except OSError:
            return   # (what is missing is made, or refused, by the caller)
        shared = parent.st_mode & stat.S_ISVTX and parent.st_mode & stat.S_IWOTH
        if shared and link.st_uid not in (os.geteuid(), parent.st_uid):
            raise InTheWay(f"cannot write into {_shown(path)}: {_shown(prefix)} is a"
                                  f" symbolic link another user put in the shared directory"
                                  f" {_shown(prefix.parent)}")


def write_file(path: str | Path, data: bytes | str, *, mode: int = 0o666) -> Path:
    """Write ``data`` as the file ``path`` (its directory must exist), as ``OutputDirectory``
    writes: through a new file renamed over the name, refusing anything but a regular file in
    the way."""
    path = Path(path)
    with OutputDirectory(path.parent, create=False) as directory:
        directory.write(path.name, data, mode=mode)
    return path


def _kind(mode: int) -> str:
    for test, name in ((stat.S_ISLNK, "a symbolic link"), (stat.S_ISFIFO, "a FIFO"),
                       (stat.S_ISDIR, "a directory"), (stat.S_ISCHR, "a device"),
                       (stat.S_ISBLK, "a device"), (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "something that is not a regular file"


def _shown(path: str | Path) -> str:
    text = str(path)
    return repr(text) if len(text) <= 200 else f"{text[:200]!r}..."


def _size(count: int) -> str:
    if count >= 2**20:
        return f"{count / 2**20:.1f} MiB"
    if count >= 2**10:
        return f"{count / 2**10:.1f} KiB"
    return f"{count} bytes"
