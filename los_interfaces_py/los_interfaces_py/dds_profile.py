"""The project's Fast DDS profile (``dds/fastdds_profile.xml``): every process of the project
that starts rclpy calls ``use_project_profile`` first.

What it changes, and why: a reliable writer learns that its readers have a sample only from
their acknowledgements, which they send when the writer's heartbeat asks; Fast DDS sends that
heartbeat every 3 s. A stopping node waits until its readers have acknowledged what it
published (``ros_params.run_node``: the last estimates and commands reach the recorder), so with
3 s heartbeats every node's exit waited for 0.3 to 2 s (the bound), and a graph's stop took
4.5 s (measured on 6.4 at ``--rate max``: the observer's drain 2.2 s, the others' exit 2.2 s);
with 0.1 s heartbeats it takes 0.7 s. A lost sample is repaired within 0.1 s for the same
reason.

A user's own profile wins: a ``FASTRTPS_DEFAULT_PROFILES_FILE`` already set is left alone, and
so is another RMW than Fast DDS's.
"""

from __future__ import annotations

import os
from collections.abc import MutableMapping
from importlib import resources
from pathlib import Path

#: The variable Fast DDS 2.x reads its default XML profiles from.
PROFILE_VARIABLE = "FASTRTPS_DEFAULT_PROFILES_FILE"
#: The RMW implementations that read it (the default RMW when none is named).
FAST_DDS_RMWS = ("", "rmw_fastrtps_cpp", "rmw_fastrtps_dynamic_cpp")


def profile_path() -> Path:
    """The installed ``fastdds_profile.xml``."""
    return Path(str(resources.files("los_interfaces_py").joinpath("dds", "fastdds_profile.xml")))


def use_project_profile(env: MutableMapping[str, str] = os.environ) -> str:
    """Set ``env``'s FASTRTPS_DEFAULT_PROFILES_FILE to the project's profile unless it is set
    already or the RMW is not Fast DDS; the profile in effect ("" for none)."""
    if env.get("RMW_IMPLEMENTATION", "") not in FAST_DDS_RMWS:
        return env.get(PROFILE_VARIABLE, "")
    return env.setdefault(PROFILE_VARIABLE, str(profile_path()))
