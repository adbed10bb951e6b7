"""Datasets and provenance: atomic Parquet writes that carry where they came from.

Every Parquet file holds, in its schema metadata under ``g2p``, the config hash of what made it,
the seed, the hash of the library code its job ran, the package versions and the git commit.
Files are written to a temporary name and renamed, so a killed job never leaves a half-written
file that looks finished; a truncated or foreign file makes the reader fail with a message
naming it. A full disk (or an exhausted quota) is one line naming the file and its results root
(:class:`DiskFullError`), the temporary file removed.
"""

from __future__ import annotations

import errno
import glob
import json
import os
import subprocess
import tempfile
import zipfile
from collections.abc import Callable
from importlib import metadata
from pathlib import Path

import numpy as np
import polars as pl
import pyarrow as pa
import pyarrow.parquet as pq

PACKAGES = ("g2p", "mujoco", "torch", "numba", "numpy", "polars", "pyarrow", "statsmodels",
            "snakemake")
META_KEY = b"g2p"
_UMASK = os.umask(0)
os.umask(_UMASK)


#: The errors of a full disk and of an exhausted quota.
DISK_FULL = (errno.ENOSPC, errno.EDQUOT)
#: The file that marks a results root (``g2p.pipeline.runlock.LOCK``, taken by every run).
RUN_LOCK_FILE = ".g2p-run.lock"


class DiskFullError(OSError):
    """A write found no space left (a full disk or quota); its message is the one line a user
    needs: the file, its results root and what to do."""


def is_disk_full(e: BaseException | None) -> bool:
    """Whether ``e``, or an error it was raised from, is a full disk or quota. Libraries that
    wrap the OSError in their own (torch's writers) keep its message, so that is read too."""
    texts = [os.strerror(n) for n in DISK_FULL]
    seen = set()
    while e is not None and id(e) not in seen:
        seen.add(id(e))
        if isinstance(e, OSError) and e.errno in DISK_FULL:
            return True
        if any(t in str(e) for t in texts):
            return True
        e = e.__cause__ or e.__context__
    return False


#: Room left on a file system below which a failed write is taken for a full disk: torch's
#: writers report one as "file write failed", without the OSError.
NO_ROOM_BYTES = 1 << 20


def no_room_left(directory: str | Path) -> bool:
    """Whether the file system of ``directory`` has (about) no space left for this user."""
    try:
        st = os.statvfs(directory)
    except OSError:
        return False
    return st.f_bavail * st.f_frsize < NO_ROOM_BYTES


def results_root_of(path: str | Path) -> Path | None:
    """The results root ``path`` lies in (its nearest directory with a run lock file), if any."""
    for d in Path(path).absolute().parents:
        if (d / RUN_LOCK_FILE).is_file():
            return d
    return None


def disk_full_error(path: str | Path, e: BaseException) -> DiskFullError:
    """The one-line error of a write of ``path`` that found the disk (or quota) full."""
    path = Path(path)
    root = results_root_of(path)
    where = f"results root {root}" if root is not None else f"{path.parent}"
    err = DiskFullError(
        f"no space left on the disk of {where} (or its quota is used up): writing {path} "
        "failed and left nothing behind; free some space (or point results_root to another "
        "disk) and run the same command again, it resumes where it stopped")
    err.errno = next((x.errno for x in (e, e.__cause__, e.__context__)
                      if isinstance(x, OSError) and x.errno in DISK_FULL), errno.ENOSPC)
    return err


def package_versions() -> dict[str, str]:
    out = {}
    for p in PACKAGES:
        try:
            out[p] = metadata.version(p)
        except metadata.PackageNotFoundError:
            out[p] = "not installed"
    return out


def git_commit(cwd: str | Path | None = None) -> str:
    """The commit of the working tree (``+dirty`` if it has changes), or 'unknown'."""
    try:
        kw = dict(cwd=cwd, capture_output=True, text=True, timeout=10)
        head = subprocess.run(["git", "rev-parse", "HEAD"], check=True, **kw).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               check=True, **kw).stdout.strip()
        return head + ("+dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def provenance(config_hash: str, seed: int | None, code_hash: str | None = None,
               **extra) -> dict:
    """The metadata every dataset carries; ``code_hash`` is the job's
    ``g2p.pipeline.codehash`` digest (the rule's ``code`` param), None outside the pipeline."""
    return {"config_hash": config_hash, "seed": seed, "code_hash": code_hash,
            "packages": package_versions(), "git_commit": git_commit(), **extra}


def remove_stale_tmp(path: str | Path) -> None:
    """Remove temporary files a killed writer of ``path`` left (``.{name}.*.tmp``).

    SIGKILL skips the cleanup of an atomic write; the rerun that rewrites ``path`` calls this
    (one job owns each output path, so no live writer's file is removed).
    """
    path = Path(path)
    for stale in path.parent.glob(f".{glob.escape(path.name)}.*.tmp"):
        stale.unlink(missing_ok=True)


def atomic_write(path: str | Path, write: Callable[[str], None]) -> Path:
    """The one way the pipeline writes a file: ``write(tmp)``, then rename onto ``path``.

    The temporary file sits beside ``path`` (same file system, so the rename is atomic) and
    gets the mode the umask gives a new file (``mkstemp`` makes 0600, which would make
    shared results unreadable to a lab's group); stale temporary files a killed writer left
    are removed first, and an exception removes this one. A full disk or quota raises
    :class:`DiskFullError` (one line naming the file and its results root). Returns ``path``.
    """
    path = Path(path)
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        remove_stale_tmp(path)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        os.close(fd)
        write(tmp)
        os.chmod(tmp, 0o666 & ~_UMASK)
        os.replace(tmp, path)
    except BaseException as e:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(e, Exception) and not isinstance(e, DiskFullError) and (
                is_disk_full(e) or no_room_left(path.parent)):
            raise disk_full_error(path, e) from e
        raise
    return path


def write_text(path: str | Path, text: str) -> Path:
    """Atomic text file (UTF-8)."""
    return atomic_write(path, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))


def write_parquet(df: pl.DataFrame, path: str | Path, meta: dict) -> None:
    """Write ``df`` atomically with ``meta`` (JSON) in the Parquet schema metadata."""
    table = df.to_arrow()
    table = table.replace_schema_metadata({**(table.schema.metadata or {}),
                                           META_KEY: json.dumps(meta, default=str).encode()})
    atomic_write(path, lambda tmp: write_arrow(table, tmp))


#: zstd's own default level; Arrow's (1) writes the per-step records 1.5 % larger in the same
#: time, and higher levels save little more at a multiple of the write time (level 15: 6 %
#: smaller, about 8 times the time; docs/performance.md).
ZSTD_LEVEL = 3


def write_arrow(table: pa.Table, path: str) -> None:
    """Parquet with zstd; float columns byte-stream-split (about half the size of plain zstd
    on the per-step records, whose float bytes compress far better split by byte position),
    the others dictionary-encoded. Any Parquet reader (pyarrow, polars, pandas, duckdb)
    decodes both."""
    floats = [f.name for f in table.schema if pa.types.is_floating(f.type)]
    others = [f.name for f in table.schema if f.name not in floats]
    pq.write_table(table, path, compression="zstd", compression_level=ZSTD_LEVEL,
                   use_byte_stream_split=floats or False, use_dictionary=others or False)


def read_parquet(path: str | Path) -> pl.DataFrame:
    """Read a dataset; a missing, truncated or corrupted file raises naming it."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"dataset {path} does not exist")
    try:
        # ParquetFile, not read_table: read_table imports pyarrow.dataset (half a second per
        # job, for nothing here: each dataset is one file).
        return pl.from_arrow(pq.ParquetFile(path).read())
    except (pa.ArrowException, OSError, ValueError) as e:
        raise ValueError(f"dataset {path} is unreadable (truncated or corrupted?): {e}") from e


def read_meta(path: str | Path) -> dict:
    """The provenance metadata of a dataset."""
    path = Path(path)
    try:
        md = pq.read_schema(path).metadata or {}
    except (pa.ArrowException, OSError) as e:
        raise ValueError(f"dataset {path} is unreadable (truncated or corrupted?): {e}") from e
    if META_KEY not in md:
        raise ValueError(f"dataset {path} has no g2p provenance metadata")
    return json.loads(md[META_KEY])


def save_npz(path: str | Path, **arrays: np.ndarray) -> None:
    """Atomic ``np.savez``."""
    def write(tmp: str) -> None:
        with open(tmp, "wb") as f:
            np.savez(f, **arrays)
    atomic_write(path, write)


def load_npz(path: str | Path) -> dict[str, np.ndarray]:
    path = Path(path)
    try:
        with np.load(path) as z:
            return {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as e:
        raise ValueError(f"array file {path} is unreadable (truncated or corrupted?): {e}") from e
