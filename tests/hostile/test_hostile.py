"""Every hostile input ends in exit 2, one line on stderr, no output and no temporary file.

Each case of hostile_inputs.CASES runs as the real command in a fresh Python
process limited to 2 GB of address space (RLIMIT_AS) and 60 s of CPU
(RLIMIT_CPU), with TMPDIR and OpenCV's OPENCV_TEMP_PATH pointing at a folder
of its own that must stay empty (OpenCV spills undecodable buffers to
``__opencv_temp.*`` there). The limits are generous bounds that a bomb blows
through at once (a 144 MP decode alone needs ~2.3 GB); the cases take about a
second each, most of it Python's start-up.
"""

import os
import resource
import subprocess
import sys

import pytest

from hostile_inputs import CASES

AS_LIMIT = 2 << 30
CPU_SECONDS = 60
WALL_SECONDS = 180  # a shared, loaded machine: the CPU limit is the real bound

_RUN = "import sys, importlib; sys.exit(importlib.import_module('shapemaps.tools.' + sys.argv[1]).main(sys.argv[2:]))"


def _limits():
    resource.setrlimit(resource.RLIMIT_AS, (AS_LIMIT, AS_LIMIT))
    resource.setrlimit(resource.RLIMIT_CPU, (CPU_SECONDS, CPU_SECONDS))


def run_case(make_input, argv, tmp_path):
    """Run one case; returns (completed process, output path, temp folder, input folder)."""
    inputs = tmp_path / "in"
    temp = tmp_path / "tmp"
    inputs.mkdir()
    temp.mkdir()
    names = {k: str(v) for k, v in make_input(inputs).items()}
    names["out"] = str(inputs / "out.png")
    env = {**os.environ, "TMPDIR": str(temp), "OPENCV_TEMP_PATH": str(temp), "OMP_NUM_THREADS": "1",
           "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "PYTHONDONTWRITEBYTECODE": "1"}
    env.pop("SHAPEMAPS_MAX_PIXELS", None)
    args = []
    for item in argv:
        if item.startswith("env:"):
            key, _, value = item[4:].partition("=")
            env[key] = value
        else:
            args.append(item.format(**names))
    before = set(os.listdir(inputs))
    proc = subprocess.run([sys.executable, "-c", _RUN, *args], capture_output=True, text=True, env=env,
                          preexec_fn=_limits, timeout=WALL_SECONDS, cwd=inputs)
    return proc, names["out"], temp, inputs, before


@pytest.mark.parametrize("name, make_input, argv", CASES, ids=[c[0] for c in CASES])
def test_hostile_input_is_refused_cleanly(name, make_input, argv, tmp_path):
    proc, out, temp, inputs, before = run_case(make_input, argv, tmp_path)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert len(lines) == 1 and "error:" in lines[0], proc.stderr[-2000:]
    assert not os.path.exists(out)
    assert set(os.listdir(inputs)) == before  # no output, no hidden temp file beside it
    assert os.listdir(temp) == []  # no /tmp/__opencv_temp.* nor any other spill
