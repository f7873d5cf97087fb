"""The marker that lets ``wakefield run`` skip the kernel warm-up: it holds only while the
package's sources, Python and numba are those the cache was built from."""

from __future__ import annotations

import os

from wakefield import kernel_cache


def test_marker_matches_until_a_source_changes(tmp_path, monkeypatch) -> None:
    pkg = tmp_path / "pkg"
    (pkg / "sim").mkdir(parents=True)
    src = pkg / "sim" / "kernel.py"
    src.write_text("x = 1\n")
    monkeypatch.setattr(kernel_cache, "PACKAGE", pkg)
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    assert kernel_cache.marker_path() == pkg / "sim" / "__pycache__" / kernel_cache.MARKER
    assert not kernel_cache.kernels_cached()  # no marker yet: warm up
    kernel_cache.mark_cached()
    assert kernel_cache.kernels_cached()
    st = src.stat()
    os.utime(src, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))  # an edit
    assert not kernel_cache.kernels_cached()
    kernel_cache.mark_cached()
    assert kernel_cache.kernels_cached()
    (pkg / "new_module.py").write_text("")  # a new source counts too
    assert not kernel_cache.kernels_cached()


def test_marker_follows_numba_cache_dir_and_a_read_only_place_costs_only_the_warm_up(
    tmp_path, monkeypatch
) -> None:
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "cache"))
    assert kernel_cache.marker_path() == tmp_path / "cache" / kernel_cache.MARKER
    kernel_cache.mark_cached()
    assert kernel_cache.kernels_cached()
    blocked = tmp_path / "file"
    blocked.write_text("")
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(blocked / "cache"))  # a folder under a file
    kernel_cache.mark_cached()  # cannot be written: no error
    assert not kernel_cache.kernels_cached()
