"""The conftest's CI rule: under ``CI``, a skip for want of a [test]-extra package fails."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

CASES = '''
import pytest

def test_needs_gsd():
    pytest.skip("could not import 'gsd': No module named 'gsd'")

def test_other_skip():
    pytest.skip("real crack photographs not found")

@pytest.mark.xfail(reason="a known defect", strict=True)
def test_known_defect():
    assert False
'''
MODULE_SKIP = 'import pytest\npytest.importorskip("pyarrow", minversion="9999")\n\ndef test_x():\n    pass\n'


def _run(tmp_path, ci, files):
    (tmp_path / "conftest.py").write_text((Path(__file__).parent / "conftest.py").read_text())
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    if ci is not None:
        env["CI"] = ci
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-rA", "-p", "no:cacheprovider",
                           str(tmp_path)], cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=120)
    return proc.returncode, proc.stdout


def test_extra_skips_fail_in_ci(tmp_path):
    code, out = _run(tmp_path, "true", {"test_cases.py": CASES})
    assert code == 1, out
    assert "FAILED test_cases.py::test_needs_gsd" in out, out
    assert "1 failed" in out and "1 skipped" in out and "1 xfailed" in out, out


def test_module_level_extra_skip_fails_collection_in_ci(tmp_path):
    code, out = _run(tmp_path, "1", {"test_module_skip.py": MODULE_SKIP})
    assert code == 2 and "ERROR test_module_skip.py" in out and "[test] extra" in out, out


def test_extra_skips_stay_skips_outside_ci(tmp_path):
    code, out = _run(tmp_path, "false", {"test_cases.py": CASES,
                                         "test_module_skip.py": MODULE_SKIP})
    assert code == 0, out
    assert "3 skipped" in out and "1 xfailed" in out, out
