"""The compiled ``specrepair`` launcher (``launcher.c``), built in place of pip's script.

pip's ``specrepair`` script starts Python before it can hand ``specrepair synth`` to the resident
solver: about 25 ms here, a quarter of the whole command on a small spec, where slugs (C++)
starts in 5 ms. The launcher is the resident's caller in C and runs Python only for what the
resident does not answer (every other command, or no resident yet), so the command behaves the
same either way. ``scripts/setup`` builds it when a C compiler is there:

    python -m services.cli.launcher [TARGET]   # default: the ``specrepair`` beside this Python

Without a compiler (``cc``, or ``$CC``) pip's script stays and says nothing different.
"""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

SOURCE = Path(__file__).with_name("launcher.c")
CFLAGS = ("-O2", "-Wall", "-Wextra")
# The tests build it a second time with these and run every launcher test on that build too
# (CI among them: gcc brings libasan and libubsan); any report fails the run.
SANITIZER_FLAGS = ("-g", "-fno-omit-frame-pointer", "-fsanitize=address,undefined",
                   "-fno-sanitize-recover=all")
ELF_MAGIC = b"\x7fELF"


class BuildError(Exception):
    """The launcher could not be built (no compiler, or it failed)."""


def default_target() -> Path:
    """The ``specrepair`` command of this interpreter's environment."""
    return Path(sys.executable).with_name("specrepair")


def compiler() -> list[str] | None:
    """The C compiler's command (``$CC`` or ``cc``); None when there is none."""
    command = shlex.split(os.environ.get("CC", "")) or ["cc"]
    return command if shutil.which(command[0]) else None


def c_string(text: str) -> str:
    """``text`` as a C string literal (octal escapes for all but plain printable ASCII)."""
    out = []
    for byte in os.fsencode(text):
        char = chr(byte)
        out.append(char if char.isascii() and char.isprintable() and char not in '"\\?'
                   else f"\\{byte:03o}")
    return '"' + "".join(out) + '"'


def build(target: Path, *, python: str | None = None, socket_name: str | None = None,
          answer_s: int | None = None, flags: tuple[str, ...] = ()) -> Path:
    """Compile the launcher into ``target`` (replaced at once, never left half-written); the
    interpreter and socket default to this one's (``resident.socket_name``), the time a
    resident has to take the request to ``resident.ANSWER_S``."""
    from services.cli import resident
    command = compiler()
    if command is None:
        raise BuildError("no C compiler (cc, or $CC)")
    defines = [f"-DSPECREPAIR_PYTHON={c_string(python or sys.executable)}",
               f"-DSPECREPAIR_SOCKET={c_string(socket_name or resident.socket_name())}"]
    seconds = resident.ANSWER_S if answer_s is None else answer_s
    defines.append(f"-DSPECREPAIR_ANSWER_S={max(1, round(seconds))}")
    target = Path(target)
    handle, scratch = tempfile.mkstemp(prefix=".specrepair-launcher-", dir=target.parent)
    os.close(handle)
    try:
        done = subprocess.run([*command, *CFLAGS, *flags, *defines, "-o", scratch,
                               str(SOURCE)], capture_output=True, text=True, timeout=120)
        if done.returncode != 0:
            raise BuildError(f"{command[0]} failed: {done.stderr.strip()[-500:]}")
        os.chmod(scratch, 0o755)
        os.replace(scratch, target)
    finally:
        if os.path.exists(scratch):
            os.unlink(scratch)
    return target


def is_compiled(path: Path) -> bool:
    """Whether ``path`` is the compiled launcher (an executable file), not pip's script."""
    try:
        with open(path, "rb") as handle:
            return handle.read(4) == ELF_MAGIC
    except OSError:
        return False


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) > 1 or argv[:1] in (["-h"], ["--help"]):
        print("usage: python -m services.cli.launcher [TARGET]", file=sys.stderr)
        return 2
    target = Path(argv[0]) if argv else default_target()
    try:
        build(target)
    except BuildError as error:
        print(f"launcher: kept {target}: {error}", file=sys.stderr)
        return 0 if compiler() is None else 1
    print(f"launcher: built {target}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
