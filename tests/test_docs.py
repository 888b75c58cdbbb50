"""The API reference (pdoc, from the docstrings) builds: tot's public modules render to HTML
without an error or a warning, and the pages carry the central names (Problem, solve, Result,
Certificate). Build it by hand with the same module list:
``python -c "import tests.test_docs as d; d.build('docs/api')"``."""
import re
import warnings
from pathlib import Path

import pytest

# tot's public API: the package and these modules (packages with their public submodules);
# the CLI (tot.commands, tot.cli), the sweep runner and private modules are not part of it
PUBLIC = ["tot", "tot.problem", "tot.result", "tot.trajectory", "tot.api", "tot.errors", "tot.spec",
          "tot.certify", "tot.solvers.base", "tot.allocation", "tot.smoothing", "tot.control", "tot.plots",
          "tot.model"]
# pdoc cannot evaluate these string annotations (names imported inside functions, or a
# NamedTuple's generated __init__, whose globals are not the module's); the page shows them as
# written. Any other warning fails the test.
KNOWN_ANNOTATIONS = [r"for tot\.recompute\.Recomputed\.__init__\. Import of np failed",
                     r"for tot\.model\.Model\.mapped\. Import of ca failed"]


def build(out) -> list[str]:
    """Render PUBLIC into directory ``out``; returns the warnings (messages) pdoc raised."""
    import pdoc
    import pdoc.render

    specs = ["tot", r"!tot\..*", *PUBLIC[1:]]  # tot alone, then only the public modules
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        pdoc.render.configure(docformat="restructuredtext", show_source=False)
        pdoc.pdoc(*specs, output_directory=Path(out))
    return [str(w.message) for w in caught]


def test_api_reference_builds(tmp_path):
    pytest.importorskip("pdoc")
    msgs = build(tmp_path)
    unexpected = [m for m in msgs if not (m.startswith("Error parsing type annotation")
                                         and any(re.search(k, m) for k in KNOWN_ANNOTATIONS))]
    assert not unexpected, "\n".join(unexpected)
    pages = {p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*.html")}
    for mod in PUBLIC:
        assert mod.replace(".", "/") + ".html" in pages, mod
    assert not any(p.startswith(("tot/commands", "tot/sweep", "tot/cli")) for p in pages), sorted(pages)
    for p in tmp_path.rglob("*.html"):  # the docstrings' rST roles became code, not raw text
        text = p.read_text()
        assert not re.search(r":(mod|func|class):`", text), p
        assert "::</p>" not in text, p  # an rST literal-block marker left as text
    top = (tmp_path / "tot.html").read_text()
    for name in ("Problem", "solve", "Result", "Certificate"):
        assert re.search(rf'id="{name}"', top) or f">{name}<" in top, name
    result = (tmp_path / "tot" / "result.html").read_text()
    assert 'id="Certificate"' in result and 'id="Result"' in result
    problem = (tmp_path / "tot" / "problem.html").read_text()
    assert 'id="Problem"' in problem
    api = (tmp_path / "tot" / "api.html").read_text()
    assert 'id="solve"' in api
