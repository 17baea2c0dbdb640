"""Track loss and recovery: a filter whose measurements the chi-square gate rejected for
``reset_after`` reports in a row has lost its object (after a sharp corner the prediction is
so far off that every detection is gated out, and the gate, which was to keep outliers out,
starves the track for ever). It starts again from its current detection (the one-point start,
``filter_start.restart_filter``); a report that passes the gate ends the row. The same for the
centralised reference (``centralised.CentralisedEKF.reset_lost``): when every detection of a
report was gated out, ``reset_after`` times in a row.

Counting only the gate's rejections keeps the rule to one threshold, the gate's: a filter with
no gate (the paper's estimator) is never reset. A filter that the health monitor left out is
not judged (it is not updated; it starts again when it is taken back).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def rows_of_misses(
    misses: NDArray[np.int64],
    judged: NDArray[np.bool_],
    rejected: NDArray[np.bool_],
    reset_after: int,
) -> tuple[NDArray[np.int64], NDArray[np.bool_]]:
    """The reports in a row each filter's gate rejected, after this report: ``misses`` (...,)
    plus one where ``rejected``, back to 0 where ``judged`` and not rejected, unchanged where
    not judged (no report, or left out); and where the row reached ``reset_after`` (> 0): the
    filters to start again (their row back to 0). ``reset_after`` 0: no reset."""
    row = np.where(rejected, misses + 1, np.where(judged, 0, misses))
    lost = (row >= reset_after) if reset_after > 0 else np.zeros(row.shape, dtype=bool)
    return np.where(lost, 0, row), lost
