"""Pure core of los_observer (numpy, scipy, filterpy; no rclpy): every model, filter and law."""
from los_observer.observer.core.fusion import (FusedEstimate, FusionError, fuse, propagate_cross_covariance, scalar_weights,
                                      trace_matrix, two_sensor_weights)
from los_observer.observer.core.guidance import GuidanceCommand, los_heading
from los_observer.observer.core.local_ekf import LocalEKF
from los_observer.observer.core.ncv import noise_gain, process_noise, transition_matrix
from los_observer.observer.core.predictor import predict_n_steps
from los_observer.observer.core.config import SensorModel
from los_observer.observer.core.tracker import FusionTracker, TrackEstimate

__all__ = ["FusedEstimate", "FusionError", "fuse", "propagate_cross_covariance", "scalar_weights", "trace_matrix",
           "two_sensor_weights", "GuidanceCommand", "los_heading", "LocalEKF", "noise_gain", "process_noise",
           "transition_matrix", "predict_n_steps", "FusionTracker", "SensorModel", "TrackEstimate"]
