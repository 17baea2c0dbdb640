"""Target simulator: motion models and noisy range-bearing sensors (pure core in ``core``)."""
