"""Pure core of the observer (numpy, scipy; no rclpy): every model, filter and law, written
once over a leading runs axis (the node runs one run, the Monte Carlo many).

- ``ncv``: the nearly-constant-velocity model (29)
- ``ekf``: the EKF's time and measurement updates (30)-(33), the one-point start
- ``fusion``: the cross-covariance (34) and the scalar-weighted fusion (35)-(37)
- ``centralised``: the centralised EKF over the stacked measurements (the reference)
- ``tracker``: one object's N local EKFs, their cross-covariances, the fusion, by phase:
  ``filter_bank`` (their state), ``sensor_set``, ``filter_start``, ``local_update`` (the
  updates and (34)), ``sensor_check`` (innovations, the health verdict), ``bank_fusion``;
  ``track_step`` (what a step produced)
- ``health``: each sensor's consistency from its normalised innovations; who is fused
- ``predictor``: the n-step predictor (40)-(41)
- ``guidance``: the LOS law (12)/(26)
- ``commander``: the predictor and the law together, the robot predicted under sent commands (42)
- ``observer``: target and robot trackers and the commander (38)-(43)
- ``config``, ``sample_assembly``, ``coasting``: the node's view of its setting and input
"""

from los_observer.observer.core.config import ObserverConfig, SensorModel
from los_observer.observer.core.fusion import (
    FusedEstimate,
    FusionError,
    fuse_batch,
    propagate_cross_covariance,
    scalar_weights_batch,
    trace_matrix,
)
from los_observer.observer.core.guidance import GuidanceCommand, los_heading_batch
from los_observer.observer.core.ncv import noise_gain, process_noise, transition_matrix
from los_observer.observer.core.observer import Observer
from los_observer.observer.core.predictor import apply_n_step, n_step_matrices
from los_observer.observer.core.track_step import TrackStep
from los_observer.observer.core.tracker import FusionTracker

__all__ = [
    "ObserverConfig",
    "SensorModel",
    "FusedEstimate",
    "FusionError",
    "fuse_batch",
    "propagate_cross_covariance",
    "scalar_weights_batch",
    "trace_matrix",
    "GuidanceCommand",
    "los_heading_batch",
    "noise_gain",
    "process_noise",
    "transition_matrix",
    "Observer",
    "apply_n_step",
    "n_step_matrices",
    "FusionTracker",
    "TrackStep",
]
