"""gcs.payload.heap: glibc's malloc thresholds are set once per process, or not at all when
GCS_MALLOC_KEEP=0 (in a child process each: the setting is the process's)."""

from __future__ import annotations

import os
import platform
import subprocess
import sys

import pytest

CODE = (
    "from gcs.payload.heap import keep_freed_blocks as k; import sys; "
    "a = k(); b = k(1, 1); sys.stdout.write(f'{a} {b}')"
)


def _run(**env: str) -> str:
    out = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True,
                         env={**os.environ, **env}, check=True, timeout=60)  # fmt: skip
    return out.stdout


@pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="mallopt is glibc's")
def test_the_thresholds_are_set_once_per_process():
    assert _run() == "True True"  # the second call keeps the first's answer


def test_gcs_malloc_keep_0_leaves_the_heap_alone():
    assert _run(GCS_MALLOC_KEEP="0") == "False False"
