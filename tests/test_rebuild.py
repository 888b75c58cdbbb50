"""A problem is rebuildable from its spec alone inside a worker process (design sweeps on Dask
send the spec, not the compiled model)."""
import multiprocessing as mp
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from tot.problem import Problem
from tot.solvers.base import get_solver
from tot.spec import parse_spec

SPEC = Path(__file__).resolve().parent.parent / "problems" / "two_link_pulley.yaml"


def _solve_in_worker(spec_dict: dict) -> float:
    problem = Problem.from_spec(parse_spec(spec_dict, "worker"))
    return get_solver("reachability").solve(problem, grid=200).duration


def test_rebuild_from_spec_in_a_spawned_worker():
    problem = Problem.from_file(SPEC)
    here = get_solver("reachability").solve(problem, grid=200).duration
    payload = problem.spec.model_dump(mode="json")  # plain data: what a sweep ships to a worker
    with ProcessPoolExecutor(max_workers=1, mp_context=mp.get_context("spawn")) as pool:
        there = pool.submit(_solve_in_worker, payload).result(timeout=120)
    assert there == here
