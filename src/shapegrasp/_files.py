"""Files in and out: output files written whole or not at all, output folders, and input files checked."""

import contextlib
import os
import secrets
from pathlib import Path

from .errors import InvalidInput

NEW_FILE_MODE = 0o666  # (octal) before the umask, as open() and every other tool create files


def _create_beside(path):
    """Create an empty, uniquely named file beside `path`, with the umask's permissions.

    Unlike ``tempfile.mkstemp`` (always 0600), the mode is ``0o666 & ~umask``
    (0644 with the usual umask 022), what the output would get from ``open``.
    """
    parent = path.parent if str(path.parent) else Path(".")
    for _ in range(100):
        tmp = parent / f".tmp-{secrets.token_hex(6)}{path.suffix}"
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, NEW_FILE_MODE)
        except FileExistsError:
            continue
        os.close(fd)
        return tmp
    raise FileExistsError(f"no free temporary name beside '{path}'")


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path beside `path`; on success it replaces `path`, on error it is removed.

    So a reader (or a crash) never sees a half-written output file. The
    file gets the permissions the umask allows (``0o666 & ~umask``), like
    any other tool's output.
    """
    path = Path(path)
    tmp = _create_beside(path)
    try:
        yield tmp
        try:
            os.replace(tmp, path)
        except OSError as exc:  # e.g. a folder of that name
            raise InvalidInput(f"cannot write '{path}': {exc.strerror}") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def check_output_folder(out):
    """:class:`InvalidInput` now if `out` cannot become an output folder (it is a file, or lies under one),
    without making it: for a run that makes it only once it has something to write."""
    out = Path(out)
    for path in (out, *out.parents):
        if path.exists():
            if not path.is_dir():
                raise InvalidInput(f"cannot create output folder '{out}': '{path}' is a file")
            return


def output_folder(out):
    """`out` as a ``Path``, the folder made (with its parents) if it is missing; :class:`InvalidInput` naming
    it when it cannot be (a file of that name, no permission)."""
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InvalidInput(f"cannot create output folder '{out}': {exc.strerror}") from None
    return out


def existing_file(path, what):
    """`path` as a ``Path`` if it is a file; else :class:`InvalidInput` ``"{what} '{path}' does not exist"`` (or
    ``"... is a folder, not a file"``)."""
    path = Path(path)
    if path.is_dir():
        raise InvalidInput(f"{what} '{path}' is a folder, not a file")
    if not path.is_file():
        raise InvalidInput(f"{what} '{path}' does not exist")
    return path
