"""los_observer.observer.core.coasting: when the observer coasts, when it withholds commands, when it stops."""

from los_observer.observer.core.coasting import Coasting

TS = 100_000_000


def test_commands_are_withheld_after_max_coast_and_detections_end_coasting():
    c = Coasting(max_coast_ns=3 * TS)
    assert not c.active and c.detections(0) is None  # detections while not coasting
    assert c.silent_sample(5 * TS) == (True, True)  # coasting starts, commands still sent
    assert [c.silent_sample(k * TS) for k in (6, 7, 8, 9)] == [
        (False, True),
        (False, True),
        (False, False),
        (False, False),
    ]
    assert not c.withholding(7 * TS) and c.withholding(8 * TS)
    assert c.detections(10 * TS) == 5 * TS and not c.active and not c.withholding(20 * TS)
    assert c.silent_sample(30 * TS) == (True, True)  # a new silence starts afresh
