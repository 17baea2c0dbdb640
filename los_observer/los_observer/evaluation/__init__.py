"""Evaluation: estimation quality against the PCRB and NEES, the ``los_evaluate``, ``los_sweep``
and ``los_bag_report`` tools and their plots. The run metrics it builds on (capture, LOS
deviation, RMSE) are the simulation's (``simulation.capture``, ``simulation.metrics``)."""
