"""Write aside, then rename: files and folders that readers see whole or not at all.

Every writer of a file or folder that another process may read at the same time
goes through :func:`atomic_file` or :func:`atomic_dir`. Both write under a
unique hidden sibling name from :func:`gotpr.store.locks.temp_sibling` (it names
its writer's pid, so :func:`gotpr.store.warehouse.leftovers` finds and judges
what a killed writer left) and rename it into place only when the block
finished without an exception; otherwise the temporary is removed and the old
target stays.

Examples
--------
>>> with atomic_file(path) as tmp:  # doctest: +SKIP
...     tmp.write_text("...")
>>> with atomic_dir(folder) as tmp:  # doctest: +SKIP
...     (tmp / "part-0.parquet").write_bytes(data)
"""

from __future__ import annotations

import contextlib
import os
import shutil
from collections.abc import Iterator
from contextlib import AbstractContextManager
from pathlib import Path

from gotpr.store import locks


@contextlib.contextmanager
def atomic_file(path: str | os.PathLike, *, keep_suffix: bool = True,
                parents: bool = True) -> Iterator[Path]:
    """Yield a temporary sibling of ``path``; rename it over ``path`` when the block succeeds.

    Parameters
    ----------
    path
        The target file.
    keep_suffix
        End the temporary name in ``path``'s suffix (``.png``) for writers that
        pick a format from it. False for caches whose reader takes any file
        with that suffix as an entry.
    parents
        Create the target's folder; False where a missing folder is the caller's
        mistake to report (``gotpr locate --map no/such/dir/m.html``).

    Yields
    ------
    Path
        The temporary file to write (it does not exist yet).
    """
    path = Path(path)
    if parents:
        path.parent.mkdir(parents=True, exist_ok=True)
    tmp = locks.temp_sibling(path) if keep_suffix else path.with_name(
        f".{path.name}{locks.unique_suffix()}")
    try:
        yield tmp
        os.replace(tmp, path)
    except OSError as exc:
        if exc.filename in (str(tmp), tmp) and exc.errno is not None:
            # The temporary name is ours, not the caller's: the error names the target.
            raise type(exc)(exc.errno, exc.strerror, str(path)) from None
        raise
    finally:
        tmp.unlink(missing_ok=True)


@contextlib.contextmanager
def atomic_dir(path: str | os.PathLike, *,
               swap_lock: AbstractContextManager | None = None) -> Iterator[Path]:
    """Yield an empty temporary sibling folder; swap it in for ``path`` when the block succeeds.

    An existing ``path`` is first moved aside (to a ``.<name>.old-<pid>-<hex>``
    sibling), then replaced, then removed, so a failure at any step leaves the
    old folder in place.

    Parameters
    ----------
    path
        The target folder; its parent is created.
    swap_lock
        Held around the two renames only (not while the block writes), so that
        concurrent writers of one target swap one at a time.

    Yields
    ------
    Path
        The temporary folder to fill.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}{locks.unique_suffix('tmp')}")
    tmp.mkdir()
    try:
        yield tmp
        with swap_lock if swap_lock is not None else contextlib.nullcontext():
            _swap_in(tmp, path)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _swap_in(tmp: Path, final: Path) -> None:
    """Replace ``final`` by ``tmp``; the old folder is moved aside first, then removed."""
    old = final.with_name(f".{final.name}{locks.unique_suffix('old')}")
    if final.exists():
        os.replace(final, old)
    try:
        os.replace(tmp, final)
    except BaseException:
        if old.exists() and not final.exists():
            os.replace(old, final)  # put the old one back: a failed swap changes nothing
        raise
    shutil.rmtree(old, ignore_errors=True)
