"""Workspace-wide test settings: DDS discovery never leaves the local host."""
import os

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


def find_executable(name: str) -> str | None:
    """An executable from this interpreter's environment (the venv's bin/), else from PATH."""
    import shutil
    import sys
    from pathlib import Path

    search = os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")])
    return shutil.which(name, path=search)
