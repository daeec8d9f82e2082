"""Output paths checked before the work, and written so a late failure loses nothing.

:func:`check_output_file` and :func:`check_output_dir` run before anything is computed: the
suffix, the directory (created if missing, refused if a parent is a file) and the right to write
there (a probe file is created and removed; an existing target is opened for update without
truncating it).  :class:`SafeOutput` then writes into a temporary file beside the target and
renames it at the end; when writing or the rename fails, the temporary file is kept and the
error says where it is.  Every problem raises :class:`OutputError` (a ConfigError: one line).
"""
import os
import tempfile
from pathlib import Path

from .config import ConfigError

__all__ = ["OutputError", "check_output_file", "check_output_dir", "SafeOutput", "free_disk_bytes"]


class OutputError(ConfigError):
    """An output path that cannot be written, or a write that failed (one line naming the option)."""


def _existing_ancestor(p: Path):
    a = p
    while not a.exists():
        if a.parent == a:
            break
        a = a.parent
    return a


def _check_writable_dir(d: Path, key, shown):
    try:
        fd, probe = tempfile.mkstemp(prefix=".rotor_twin_probe_", dir=d)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise OutputError(f"{key}: {shown}: cannot write in {d} ({exc.strerror})") from None


def check_output_dir(path, key):
    """Make sure ``path`` is (or can be created as) a writable directory; create it. Returns a Path."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise OutputError(f"{key}: {path} exists and is not a directory")
    a = _existing_ancestor(p)
    if not a.is_dir():
        raise OutputError(f"{key}: {path}: {a} is not a directory")
    _check_writable_dir(a, key, path)
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{key}: {path}: cannot create the directory ({exc.strerror})") from None
    _check_writable_dir(p, key, path)
    return p


def check_output_file(path, key, suffixes=None, create_parents=True):
    """Check an output file before the work: suffix, directory, right to write. Returns a Path.

    Parameters
    ----------
    path : str or Path
    key : str
        The option or parameter that named it (``--out``), for the message.
    suffixes : tuple of str, optional
        Allowed suffixes, lower case with the dot (``(".csv", ".npz")``).
    create_parents : bool
        Create a missing directory (the CLI does); otherwise a missing directory is an error.
    """
    p = Path(path)
    if not str(path):
        raise OutputError(f"{key}: empty path")
    if suffixes and p.suffix.lower() not in suffixes:
        raise OutputError(f"{key}: {path} must end in {', '.join(suffixes[:-1])}{' or ' if len(suffixes) > 1 else ''}"
                          f"{suffixes[-1]}")
    if p.is_dir():
        raise OutputError(f"{key}: {path} is a directory; give a file name")
    a = _existing_ancestor(p.parent)
    if not a.is_dir():
        raise OutputError(f"{key}: {path}: {a} is not a directory")
    if not create_parents and a != p.parent:
        raise OutputError(f"{key}: {path}: the directory {p.parent} does not exist")
    _check_writable_dir(a, key, path)
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{key}: {path}: cannot create the directory {p.parent} ({exc.strerror})") from None
    if p.exists():
        try:
            with open(p, "r+b"):
                pass
        except OSError as exc:
            raise OutputError(f"{key}: {path} exists and cannot be overwritten ({exc.strerror})") from None
    return p


def free_disk_bytes(path):
    """Free space [bytes] on the file system holding ``path`` (or its nearest existing parent)."""
    st = os.statvfs(_existing_ancestor(Path(path).absolute()))
    return st.f_bavail * st.f_frsize


class SafeOutput:
    """Write ``target`` through a temporary file beside it; rename at the end, keep it on failure.

    >>> with SafeOutput("run.csv", "--out") as tmp:   # doctest: +SKIP
    ...     write_everything(tmp)

    On an OSError inside the block or at the rename, the temporary file is kept and
    :class:`OutputError` says what failed and where the data computed so far is.
    """

    def __init__(self, target, key):
        self.target = Path(target)
        self.key = key
        # keep the suffix: writers (matplotlib, numpy) choose the format by it
        fd, tmp = tempfile.mkstemp(prefix=f".{self.target.stem}.partial-", suffix=self.target.suffix,
                                   dir=self.target.parent)
        os.close(fd)
        self.tmp = Path(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(self.tmp, 0o666 & ~umask)      # mkstemp makes it private; the result should not be

    def __enter__(self):
        return self.tmp

    def fail(self, exc):
        """The OutputError for a write that failed with ``exc``; the temporary file is kept."""
        size = self.tmp.stat().st_size if self.tmp.exists() else 0
        reason = getattr(exc, "strerror", None) or str(exc)
        err = OutputError(f"{self.key}: writing {self.target} failed ({reason}); what was written so far "
                          f"({size} bytes) is kept in {self.tmp}")
        err.exit_status = 1           # the input was fine; the machine failed
        return err

    def commit(self):
        """Rename the temporary file onto the target; return None, or the OutputError (file kept)."""
        try:
            os.replace(self.tmp, self.target)
        except OSError as e:
            return self.fail(e)
        return None

    def discard(self):
        """Remove the temporary file (the work failed before it wrote anything worth keeping)."""
        self.tmp.unlink(missing_ok=True)

    def __exit__(self, exc_type, exc, tb):
        if exc_type is not None:
            if isinstance(exc, OSError):
                raise self.fail(exc) from None
            if not isinstance(exc, KeyboardInterrupt):
                self.tmp.unlink(missing_ok=True)
            return False
        try:
            os.replace(self.tmp, self.target)
        except OSError as e:
            raise self.fail(e) from None
        return False
