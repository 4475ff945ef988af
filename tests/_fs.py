"""File-system helpers shared by the tests."""

import os
import shutil
import subprocess


def make_unwritable(folder):
    """Make ``folder`` refuse new files; return an undo function, or None if impossible here."""
    folder.chmod(0o555)
    undo = [lambda: folder.chmod(0o755)]
    if os.geteuid() == 0 and shutil.which("chattr"):  # root ignores modes; try the immutable flag
        r = subprocess.run(["chattr", "+i", str(folder)], capture_output=True)
        if r.returncode == 0:
            undo.insert(0, lambda: subprocess.run(["chattr", "-i", str(folder)], check=True))
    try:
        (folder / "x").write_text("x")
    except OSError:
        return lambda: [u() for u in undo]
    os.unlink(folder / "x")
    for u in undo:
        u()
    return None
