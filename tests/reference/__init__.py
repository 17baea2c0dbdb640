"""A frozen, independent reference for the observer's one core: the per-run observer and
offline simulator as they were written on filterpy's ExtendedKalmanFilter before the core
was unified (scalar code, one run at a time). Tests hold the package's batched core to it
(tests/unit/test_batch.py, test_reference.py); nothing in the packages imports it."""
