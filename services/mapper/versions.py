"""Map versions that never go back, across restarts (a restarted mapper resumed from its
last snapshot at version 1338 after publishing 1369, and its followers kept planning on a copy
whose version it would reach again with other content).

Versions are handed out from blocks reserved on disk before use (the hi/lo scheme of database id
generators): DIR/VERSIONS holds a number above every version published so far, written (atomically)
each time the current block runs out, so a restart, however abrupt, starts above it. Without a
folder there is nothing to resume from and versions start at the resumed snapshot's or 0.
"""

import logging
import os
from pathlib import Path

from liftnav.state_files import WriteHealth

log = logging.getLogger(__name__)
BLOCK = 1000  # versions reserved per write: one small write every BLOCK map updates


class MapVersions:
    def __init__(self, directory: Path | None, *, resumed: int = 0) -> None:
        self.directory = None if directory is None else Path(directory)
        self.current = resumed
        self._reserved = 0
        if self.directory is not None:
            self._reserved = self._read()
            self.current = max(resumed, self._reserved)
        self.writes = WriteHealth("map version reservation", self.path)

    @property
    def path(self) -> Path | None:
        return None if self.directory is None else self.directory / "VERSIONS"

    def _read(self) -> int:
        path = self.path
        if not path.is_file():
            return 0
        try:
            return int(path.read_text().strip())
        except (OSError, ValueError) as exc:
            log.error("the map version reservation %s could not be read (%s); going on from the snapshot", path, exc)
            return 0

    def next(self) -> int:
        """The next version, reserving a new block on disk first when the current one is used up."""
        if self.directory is not None and self.current + 1 >= self._reserved:
            reserved = self.current + 1 + BLOCK
            tmp = self.path.with_name(f".VERSIONS.tmp-{os.getpid()}")
            try:
                self.directory.mkdir(parents=True, exist_ok=True)
                tmp.write_text(f"{reserved}\n")
                os.replace(tmp, self.path)
                self._reserved = reserved
                self.writes.succeeded()
            except OSError as exc:  # versions still rise; only a restart could reuse some
                self.writes.failed(exc)
        self.current += 1
        return self.current
