"""The numba cache guard (``_crackscale_io.drop_stale_cache``).

numba re-validates a cached kernel against its own file only; a kernel that inlines one
from another file keeps the callee's old code. The guard drops a package's cache when
any of its kernel files changed.
"""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import _crackscale_io as io

ROOT = Path(__file__).resolve().parents[1]


def _write(path, text):
    path.write_text(textwrap.dedent(text))
    # numba compares modification times: make each edit visibly newer
    st = path.stat()
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns + 2_000_000_000))


def test_stamp_matches_until_a_kernel_file_changes(tmp_path):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    _write(pkg / "kern.py", "import numba\n")
    _write(pkg / "plain.py", "x = 1\n")
    cache = pkg / "__pycache__"
    cache.mkdir()
    (cache / "kern.f-1.py311.nbi").write_bytes(b"index")
    (cache / "kern.f-1.py311.1.nbc").write_bytes(b"code")
    (cache / "plain.cpython-311.pyc").write_bytes(b"pyc")
    assert io.kernel_sources(pkg) == [pkg / "kern.py"]
    assert io.drop_stale_cache(pkg)  # no stamp yet: drop, then stamp
    assert sorted(p.name for p in cache.iterdir()) == [io.NUMBA_STAMP,
                                                       "plain.cpython-311.pyc"]
    (cache / "kern.f-1.py311.nbi").write_bytes(b"index")
    assert not io.drop_stale_cache(pkg)  # unchanged: the cache stays
    assert (cache / "kern.f-1.py311.nbi").exists()
    _write(pkg / "plain.py", "x = 2\n")  # not a kernel file
    assert not io.drop_stale_cache(pkg)
    _write(pkg / "kern.py", "import numba\nY = 3\n")
    assert io.drop_stale_cache(pkg)
    assert not (cache / "kern.f-1.py311.nbi").exists()
    # an extra source (another package's kernels) counts as well
    other = tmp_path / "other.py"
    other.write_text("a = 1\n")
    assert io.drop_stale_cache(pkg, [other])
    assert not io.drop_stale_cache(pkg, [other])
    other.write_text("a = 2\n")
    assert io.drop_stale_cache(pkg, [other])


_CALLEE = """
    from numba import njit

    @njit(cache=True, inline="always")
    def value():
        return {value}
"""
_CALLER = """
    from numba import njit

    from . import callee

    @njit(cache=True)
    def twice():
        return 2.0 * callee.value()
"""


def _package(root, name, guarded):
    pkg = root / name
    pkg.mkdir()
    init = "from pathlib import Path\n"
    if guarded:
        init += ("from _crackscale_io import drop_stale_cache\n"
                 "drop_stale_cache(Path(__file__).resolve().parent)\n")
    _write(pkg / "__init__.py", init)
    _write(pkg / "callee.py", _CALLEE.format(value=1.0))
    _write(pkg / "caller.py", _CALLER)
    return pkg


def _twice(root, name):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(root), str(ROOT)]))
    env.pop("NUMBA_CACHE_DIR", None)
    out = subprocess.run([sys.executable, "-c",
                          f"from {name} import caller; print(caller.twice())"],
                         env=env, capture_output=True, text=True, check=True, cwd=root)
    return float(out.stdout.split()[-1])


@pytest.mark.parametrize("guarded", [False, True])
def test_an_edit_of_an_inlined_kernel_reaches_its_cached_caller(tmp_path, guarded):
    name = "guarded_pkg" if guarded else "plain_pkg"
    pkg = _package(tmp_path, name, guarded)
    assert _twice(tmp_path, name) == 2.0
    _write(pkg / "callee.py", _CALLEE.format(value=5.0))
    value = _twice(tmp_path, name)
    if not guarded and value == 10.0:
        pytest.skip("this numba re-validates a cache against the files it inlines")
    # numba alone reuses the caller's cache with the old callee inlined (the control,
    # which shows the check can fail); the guard drops it
    assert value == (10.0 if guarded else 2.0)


def test_dem_and_crackvision_are_guarded():
    import crackvision
    import dem

    for mod in (dem, crackvision):
        stamp = Path(mod.__file__).resolve().parent / "__pycache__" / io.NUMBA_STAMP
        if os.access(stamp.parent, os.W_OK):
            assert stamp.read_text().strip() == io._digest(
                io._kernel_texts(stamp.parent.parent))
