"""Remove the Fast DDS shared-memory files that dead processes left in /dev/shm.

Fast DDS's shared-memory transport keeps, per participant and per port, a segment
``/dev/shm/fastrtps_<name>``, a lock file ``fastrtps_<name>_el`` that every process using the
segment holds locked (flock) while it lives, and for ports a named semaphore
``sem.fastrtps_<name>_mutex``. A process killed with SIGKILL cannot remove them; port
segments stay behind (without their lock file) even after clean exits. Measured
here: with a few hundred such files left by earlier runs, a 6.4 graph at x5 got commands
500 ms late and captured 1.4 s later; with them removed, none was late. A segment whose lock
file nobody holds any more belongs to dead processes only, and is removed (as eProsima's
``fastdds shm clean`` does). Pure Python, no rclpy.
"""

from __future__ import annotations

import fcntl
import os
from pathlib import Path

SHM_DIR = Path("/dev/shm")
PREFIX = "fastrtps_"
LOCK_SUFFIX = "_el"


def _lock_is_free(lock_file: Path) -> bool:
    """True when no process holds ``lock_file`` locked (shared or exclusive)."""
    try:
        fd = os.open(lock_file, os.O_RDONLY)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return False
    else:
        fcntl.flock(fd, fcntl.LOCK_UN)
        return True
    finally:
        os.close(fd)


def stale_segments(shm_dir: Path = SHM_DIR) -> list[str]:
    """Names (``fastrtps_...``) of the segments that no live process holds: their lock file is
    free, or gone (every process that used it has left)."""
    try:
        names = {p.name for p in shm_dir.glob(f"{PREFIX}*")}
    except OSError:
        return []
    segments = {n[: -len(LOCK_SUFFIX)] if n.endswith(LOCK_SUFFIX) else n for n in names}
    return sorted(
        name
        for name in segments
        if f"{name}{LOCK_SUFFIX}" not in names or _lock_is_free(shm_dir / f"{name}{LOCK_SUFFIX}")
    )


def remove_stale_segments(shm_dir: Path = SHM_DIR) -> list[str]:
    """Remove every stale segment with its lock file and semaphore; returns their names.

    Run it when none of your own Fast DDS processes is starting: a segment is created a moment
    before its lock is taken."""
    removed = []
    for name in stale_segments(shm_dir):
        for path in (
            shm_dir / name,
            shm_dir / f"sem.{name}_mutex",
            shm_dir / f"{name}{LOCK_SUFFIX}",
        ):
            try:
                path.unlink()
            except FileNotFoundError:
                pass
            except OSError:
                break  # not ours to remove (permissions): leave the rest, lock file last
        removed.append(name)
    return removed
