"""The node parameters of the sample grid, shared by target_sim and range_sensor."""
from __future__ import annotations

from los_interfaces_py.ros_params import Param

from los_target_sim.core.sampling import sample_period_ns


def sample_time_problem(value: float) -> str | None:
    """Why ``value`` cannot be the sample time (a whole number of ns), or None."""
    try:
        sample_period_ns(value)
    except ValueError as error:
        return str(error).replace("sample_time ", "")
    return None


GRID_PARAMETERS = (
    Param("sample_time", 0.1, "sample time T_s [s]; stamps lie on t_k = k T_s of ROS time", min=0.0,
          check=sample_time_problem),
    Param("time_origin", 0.0, "ROS time [s] of scenario time 0; negative: the first grid point at or after "
          "this node's start"),
)
