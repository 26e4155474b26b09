"""A kernel module's numba cache follows the files it compiles in (``maps._kernel_cache``):
numba itself invalidates a cached function only when its own file changes."""

from __future__ import annotations

import os

from quadlab.maps._kernel_cache import refresh_cache


def test_a_kernels_cache_is_dropped_when_a_file_it_inlines_changes(tmp_path):
    """The first look writes the stamp (and drops a cache it cannot vouch for); an
    unchanged dependency keeps the cache; a changed one (size or time) drops the module's
    cache files, and only its."""
    module, dep = tmp_path / "kern.py", tmp_path / "dep.py"
    module.write_text("# kernel\n")
    dep.write_text("x = 1\n")
    cache = tmp_path / "__pycache__"
    cache.mkdir()

    def fill() -> list:
        files = [cache / "kern.fly-12.py311.nbi", cache / "kern.fly-12.py311.1.nbc"]
        for f in files:
            f.write_bytes(b"cached")
        return files

    other = cache / "dep.f-3.py311.nbi"
    other.write_bytes(b"cached")
    files = fill()
    assert refresh_cache(str(module), [str(dep)])
    assert not any(f.exists() for f in files) and other.exists()
    files = fill()
    assert not refresh_cache(str(module), [str(dep)])
    assert all(f.exists() for f in files)
    dep.write_text("x = 2  # changed\n")
    assert refresh_cache(str(module), [str(dep)])
    assert not any(f.exists() for f in files) and other.exists()
    files = fill()
    st = os.stat(dep)
    os.utime(dep, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000_000))
    assert refresh_cache(str(module), [str(dep)])
    assert not any(f.exists() for f in files)
