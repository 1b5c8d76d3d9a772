"""crackvision.reuse_freed_memory: the allocator setting of analysis processes."""


def test_reuse_freed_memory_takes_effect_on_glibc_and_is_idempotent():
    import platform
    import subprocess
    import sys

    code = ("import crackvision, numpy as np; a = crackvision.reuse_freed_memory(); "
            "b = crackvision.reuse_freed_memory(); x = np.ones((4096, 4096), np.float32); "
            "del x; y = np.ones((4096, 4096), np.float32); "
            "core = getattr(np, '_core', None) or np.core; "
            "huge = core.multiarray._set_madvise_hugepage(False); "
            "print(a, b, float(y.sum()), huge)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    a, b, total, huge = out.stdout.split()
    glibc = sys.platform.startswith("linux") and platform.libc_ver()[0] == "glibc"
    assert a == b == str(glibc)
    assert float(total) == 4096 * 4096  # arrays still allocate and fill correctly
    if glibc:  # NumPy's huge-page requests are off (the switch returns its last state)
        assert huge == "False"
