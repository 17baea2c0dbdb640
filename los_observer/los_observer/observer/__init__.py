"""The observer role: its pure core (``core``: models, filters, fusion, predictor, LOS law)
and the ROS node that wraps it (``node``)."""
