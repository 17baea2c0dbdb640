"""los_interfaces_py.shm_cleanup: stale Fast DDS segments (lock free) go, held ones stay."""

import fcntl
import os

from los_interfaces_py import shm_cleanup


def make_segment(folder, name, semaphore=False):
    (folder / name).write_bytes(b"\0" * 64)
    (folder / f"{name}_el").touch()
    if semaphore:
        (folder / f"sem.{name}_mutex").write_bytes(b"\0" * 32)


def test_only_segments_nobody_holds_are_removed(tmp_path):
    make_segment(tmp_path, "fastrtps_dead0001")
    make_segment(tmp_path, "fastrtps_port7011", semaphore=True)
    make_segment(tmp_path, "fastrtps_alive002")
    (tmp_path / "lttng-ust-wait-6").touch()  # not Fast DDS: never touched
    holder = os.open(tmp_path / "fastrtps_alive002_el", os.O_RDONLY)
    fcntl.flock(holder, fcntl.LOCK_SH)  # a live process's shared lock
    try:
        assert shm_cleanup.stale_segments(tmp_path) == ["fastrtps_dead0001", "fastrtps_port7011"]
        assert shm_cleanup.remove_stale_segments(tmp_path) == [
            "fastrtps_dead0001",
            "fastrtps_port7011",
        ]
    finally:
        os.close(holder)
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "fastrtps_alive002",
        "fastrtps_alive002_el",
        "lttng-ust-wait-6",
    ]
    assert shm_cleanup.remove_stale_segments(tmp_path) == [
        "fastrtps_alive002"
    ]  # released: stale now


def test_a_missing_folder_or_file_is_no_error(tmp_path):
    assert shm_cleanup.remove_stale_segments(tmp_path / "none") == []
    (tmp_path / "fastrtps_lonely_el").touch()  # a lock file without its segment
    (tmp_path / "fastrtps_port7000").touch()  # a port segment every user has left
    (tmp_path / "sem.fastrtps_port7000_mutex").touch()
    assert shm_cleanup.remove_stale_segments(tmp_path) == ["fastrtps_lonely", "fastrtps_port7000"]
    assert list(tmp_path.iterdir()) == []
