"""Ctrl-C during a real ``piezokit run``: ``interrupted`` on stderr, exit 130, no folder left.

The command runs in a subprocess that receives SIGINT while it works. The run is long enough
(a million plant steps, then figures and HDF5) that it cannot finish between the moment its
temporary folder appears and the signal; the polling caps below only avoid a hang.
"""

import os
import signal
import subprocess
import sys
import time
from importlib import resources
from pathlib import Path

import pytest

import piezokit

SRC = str(Path(piezokit.__file__).resolve().parents[1])


def _child_sigint_default():
    # a parent started in the background of a non-interactive shell ignores SIGINT, and
    # children inherit that; the test needs Python's normal Ctrl-C handling in the child
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.slow
def test_sigint_during_run_exits_130_and_leaves_no_folder(tmp_path):
    text = resources.files("piezokit.scenarios").joinpath("single-axis-raster.toml").read_text()
    scenario = tmp_path / "long.toml"
    scenario.write_text(text.replace("duration = 0.05 ", "duration = 1.0 "))
    parent = tmp_path / "runs"
    parent.mkdir()
    out = parent / "run"
    env = dict(os.environ, PYTHONPATH=SRC + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.Popen([sys.executable, "-m", "piezokit.cli.main", "run", str(scenario), "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env,
                            preexec_fn=_child_sigint_default)
    try:
        deadline = time.monotonic() + 300  # only against a hang (first run compiles the kernels)
        while not any(p.name.startswith(".run.tmp-") for p in parent.iterdir()):
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "the temporary run folder never appeared"
            time.sleep(0.01)
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130, (proc.returncode, stderr.decode())
    assert stderr.decode().strip().splitlines()[-1] == "interrupted", stderr.decode()
    assert "Traceback" not in stderr.decode()
    assert os.listdir(parent) == []  # neither the run folder nor the temporary one
