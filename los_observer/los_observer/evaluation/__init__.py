"""Evaluation: run metrics (capture, LOS deviation, RMSE), estimation quality against the
PCRB and NEES, the ``los_evaluate``, ``los_sweep`` and ``los_bag_report`` tools and their
plots."""
