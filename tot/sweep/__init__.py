"""Structure and control co-design sweeps (paper Sec. 9, "future work").

Which geometry and tendon network move a given task fastest? Sweep numeric spec entries over
a full grid or a Latin hypercube, solve and certify the minimum-time problem of every
candidate on dask.distributed, and keep every row, failures included.

- :mod:`.space`: ``KEY=LO:HI:N`` parameters, designs, resolved candidate specs and their keys;
- :mod:`.evaluate`: one candidate in a worker, parse_spec -> Problem.from_spec -> solve -> row;
- :mod:`.store`: the Parquet dataset OUT/table/ (one part file per batch, atomic writes);
- :mod:`.runner`: LocalCluster / scheduler address / plain loop, as_completed, resume;
- :mod:`.outputs`: results.parquet / .csv, best.yaml, sweep.json, the Pareto plot;
- :mod:`.study`: shipped studies (problems/studies/*.yaml), several sweeps and one curve plot.
"""
from .evaluate import COLUMNS, STATUSES, TIMING, evaluate
from .outputs import best_key, strip_none, write_outputs
from .runner import Outcome, default_workers, final_table, run_sweep
from .space import Param, SweepPoint, candidate_key, candidates, parse_param

__all__ = ["COLUMNS", "STATUSES", "TIMING", "Outcome", "Param", "SweepPoint", "best_key", "candidate_key",
           "candidates", "default_workers", "evaluate", "final_table", "parse_param", "run_sweep",
           "strip_none", "write_outputs", "base_spec"]


def base_spec(path) -> dict:
    """The base of a sweep: the spec file validated and dumped to plain data with every default
    written out (so that entries left to their default, such as margin, can be swept)."""
    from ..spec import load_spec

    return load_spec(path).model_dump(mode="json")
