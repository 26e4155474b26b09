"""Keeping a compiled kernel's numba cache in step with the files it compiles in.

numba invalidates a cached function when its own file changes, not when a jitted function
it calls from another file does (numba PR #8396, not merged). A kernel module that inlines
kernels of other files calls ``refresh_cache`` at its import, before any dispatch: when one
of those files has changed since the module's cache was written, the module's cache files
are deleted and numba compiles it afresh. It looks after the cache beside the module (the
checkout's or the installation's ``__pycache__``); a cache numba keeps elsewhere
(``NUMBA_CACHE_DIR``, or a read-only installation's user cache) is not looked after.
"""

from __future__ import annotations

import os
from pathlib import Path


def _stamp(files: list[Path]) -> str:
    """The files' names, modification times (ns) and sizes, one line each."""
    lines = []
    for f in files:
        st = os.stat(f)
        lines.append(f"{f.name} {st.st_mtime_ns} {st.st_size}")
    return "\n".join(lines)


def refresh_cache(module_file: str, depends_on: list[str]) -> bool:
    """Delete the numba cache of the module at ``module_file`` when one of the files
    ``depends_on`` (paths of the modules whose kernels it inlines) changed since the stamp
    written beside that cache (``__pycache__/<module>.deps``); returns whether it did.
    Silent where the folder cannot be written (numba then caches elsewhere)."""
    here = Path(module_file)
    folder = here.parent / "__pycache__"
    stamp_file = folder / f"{here.stem}.deps"
    stamp = _stamp([Path(f) for f in depends_on])
    try:
        if stamp_file.read_text(encoding="utf-8") == stamp:
            return False
    except OSError:
        pass
    try:
        for cached in folder.glob(f"{here.stem}.*.nb[ic]"):
            cached.unlink(missing_ok=True)
        folder.mkdir(exist_ok=True)
        stamp_file.write_text(stamp, encoding="utf-8")
    except OSError:
        return False
    return True
