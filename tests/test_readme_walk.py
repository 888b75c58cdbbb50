"""What a newcomer meets beyond the README's own commands (issue 26): ``tot sweep`` prints no
Dask warnings (its shutdown once printed 'Worker process still alive after 4.0 seconds,
killing'), its errors still show, and Dask's logging is as before once the sweep's stack closes."""
import logging
from contextlib import ExitStack


def test_sweep_silences_dask_warnings():
    from tot.sweep.cluster import _quiet_dask

    nanny = logging.getLogger("distributed.nanny")  # where the 'still alive' warning comes from
    before = logging.getLogger("distributed").level
    assert nanny.isEnabledFor(logging.WARNING) or before == 0
    with ExitStack() as stack:
        _quiet_dask(stack)
        assert not nanny.isEnabledFor(logging.WARNING)
        assert nanny.isEnabledFor(logging.ERROR)
    assert logging.getLogger("distributed").level == before
    assert nanny.isEnabledFor(logging.WARNING)
