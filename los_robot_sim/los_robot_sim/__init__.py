"""Robot simulator: the paper's point robot (pure core in ``core``)."""
