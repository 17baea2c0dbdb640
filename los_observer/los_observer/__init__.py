"""Observer: estimation (local EKFs, cross-covariance, scalar-weighted fusion, centralised
EKF, n-step predictor), the LOS guidance law and the offline simulator.

The pure core lives in ``los_observer.observer.core`` (numpy, scipy, filterpy; no rclpy).
"""
