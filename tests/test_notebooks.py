"""Every notebook (jupytext percent script in notebooks/) runs top to bottom without error.

A notebook that needs packages not yet in tot names them in a markdown line
``# requires: tot.smoothing, tot.control`` and is skipped (with the reason) until they exist."""
import importlib.util
import re
import time
from pathlib import Path

import pytest

NOTEBOOKS = sorted((Path(__file__).resolve().parent.parent / "notebooks").glob("[0-9]*.py"))
TIMEOUT = 180  # s per cell


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs(path, tmp_path):
    jupytext = pytest.importorskip("jupytext")
    nbclient = pytest.importorskip("nbclient")
    m = re.search(r"^# requires: (.+)$", path.read_text(), flags=re.M)
    missing = [x.strip() for x in (m.group(1).split(",") if m else []) if importlib.util.find_spec(x.strip()) is None]
    if missing:
        pytest.skip(f"{path.name} needs {', '.join(missing)} (not in tot yet)")
    nb = jupytext.read(path)
    t0 = time.perf_counter()
    client = nbclient.NotebookClient(nb, timeout=TIMEOUT, kernel_name="python3",
                                     resources={"metadata": {"path": str(path.parent)}})
    client.execute()
    print(f"{path.name}: {time.perf_counter() - t0:.1f} s")
