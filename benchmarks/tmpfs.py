"""A folder on a tmpfs of its own (root mounts it), so that a disk that is read-only or full is
real: the soak's state folder and the tests' small disk."""

import contextlib
import os
import shutil
import subprocess
from pathlib import Path


class Tmpfs:
    """A folder on a tmpfs of its own, so that read-only and full are real."""

    def __init__(self, path: Path, size_mb: int) -> None:
        self.path, self.size_mb = path, size_mb
        self.mounted = False
        self.why_not = ""

    def __enter__(self) -> "Tmpfs":
        if self.path.exists() and not os.path.ismount(self.path):
            shutil.rmtree(self.path)  # a previous run's, when it could not mount
        self.path.mkdir(parents=True, exist_ok=True)
        result = subprocess.run(
            ["mount", "-t", "tmpfs", "-o", f"size={self.size_mb}m", "tmpfs", str(self.path)],
            capture_output=True,
            text=True,
        )
        self.mounted = result.returncode == 0
        if not self.mounted:
            self.why_not = f"could not mount a tmpfs on {self.path} ({result.stderr.strip()})"
        return self

    def __exit__(self, *exc) -> None:
        if self.mounted:
            subprocess.run(["mount", "-o", "remount,rw", str(self.path)], check=False)
            subprocess.run(["umount", "-l", str(self.path)], check=False)

    def read_only(self, on: bool) -> None:
        subprocess.run(["mount", "-o", f"remount,{'ro' if on else 'rw'}", str(self.path)], check=True)

    def fill(self) -> Path:
        """Writes a filler file until the disk is full."""
        filler = self.path / "filler"
        with open(filler, "wb") as file, contextlib.suppress(OSError):
            chunk = b"\0" * (1 << 20)
            while True:
                file.write(chunk)
                file.flush()
        return filler
