"""numba's cache and kernels that call kernels of other files (ebooster_common.arrays).

numba invalidates a cached kernel when its own source file changes, not when a compiled
function it calls from another file does: the old machine code would go on running. The
controller's step calls pid.py's, the offline runner's block calls the plant's and the
controller's; ``njit_calling`` puts the callees' source hashes into the cached code's stamp.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path


def _run(where: Path) -> str:
    env = dict(os.environ, PYTHONPATH=f"{where}{os.pathsep}{os.environ.get('PYTHONPATH', '')}")
    env.pop("NUMBA_DISABLE_JIT", None)
    code = "import caller; print(caller.twice(1.0))"
    out = subprocess.run([sys.executable, "-c", code], env=env, cwd=where, capture_output=True)
    assert out.returncode == 0, out.stderr.decode()
    return out.stdout.decode().strip()


def test_a_changed_callee_in_another_file_recompiles_the_caller(tmp_path: Path) -> None:
    callee = tmp_path / "callee.py"
    callee.write_text(
        "from ebooster_common.arrays import njit\n\n@njit\ndef step(x):\n    return x + 1.0\n"
    )
    (tmp_path / "caller.py").write_text(
        "import callee\nfrom ebooster_common.arrays import njit_calling\n\n"
        "@njit_calling(callee)\ndef twice(x):\n    return callee.step(callee.step(x))\n"
    )
    assert _run(tmp_path) == "3.0"  # compiled and cached
    assert list((tmp_path / "__pycache__").glob("caller.twice-*.nbi"))
    assert _run(tmp_path) == "3.0"  # from the cache
    callee.write_text(callee.read_text().replace("x + 1.0", "x + 10.0"))
    assert _run(tmp_path) == "21.0"  # the caller was not taken from the stale cache


def test_load_compiled_loads_every_cached_overload_before_the_first_call(tmp_path: Path) -> None:
    """A node's loop must not pay numba's lazy load at a kernel's first call (~0.5 s for the
    first kernel of a process): spin_node loads the cached code of every kernel at start."""
    (tmp_path / "caller.py").write_text(
        "from ebooster_common.arrays import njit\n\n@njit\ndef twice(x):\n    return 2.0 * x\n\n"
        "@njit\ndef never_called(x):\n    return x\n"
    )
    env = dict(os.environ, PYTHONPATH=f"{tmp_path}{os.pathsep}{os.environ.get('PYTHONPATH', '')}")
    env.pop("NUMBA_DISABLE_JIT", None)

    def run(code: str) -> str:
        out = subprocess.run(
            [sys.executable, "-c", code], env=env, cwd=tmp_path, capture_output=True
        )
        assert out.returncode == 0, out.stderr.decode()
        return out.stdout.decode().strip()

    # Cache an int and a float overload of twice; never_called has no cached code.
    assert run("import caller; print(caller.twice(1.0), caller.twice(2))") == "2.0 4.0"
    probe = (
        "import caller; from ebooster_common.arrays import load_compiled; "
        "before = len(caller.twice.overloads); n = load_compiled(); "
        "print(before, n, len(caller.twice.overloads), len(caller.never_called.overloads), "
        "caller.twice(3.0))"
    )
    assert run(probe) == "0 2 2 0 6.0"
