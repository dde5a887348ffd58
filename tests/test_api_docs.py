"""The public API's docstrings: Args, Returns and Raises sections, and an example that runs.

Each example is a doctest, run here on the numpy backend (a few hundred milliseconds in all), so
that a docstring that stops telling the truth fails the suite."""
from __future__ import annotations

import doctest
import io

import pytest

import explorer
import kernels

API = {
    "explorer.solve": lambda: explorer.solve,
    "explorer.solve_problems": lambda: explorer.solve_problems,
    "explorer.sweep": lambda: explorer.sweep,
    "explorer.DLACCurve": lambda: explorer.DLACCurve,
    "explorer.spline": lambda: explorer.spline,
    "kernels.get_backend": lambda: kernels.get_backend,
}
SECTIONS = {"explorer.DLACCurve": ("Args:", "Raises:", "Example:")}   # a class: no Returns


@pytest.mark.parametrize("name", sorted(API))
def test_docstring_has_sections_and_its_example_runs(name):
    obj = API[name]()
    doc = obj.__doc__ or ""
    for section in SECTIONS.get(name, ("Args:", "Returns:", "Raises:", "Example:")):
        assert f"\n    {section}\n" in doc, f"{name}: no {section} section"
    (test,) = doctest.DocTestFinder(recurse=False).find(obj, name, globs={})
    assert len(test.examples) >= 2, f"{name}: no doctested example"
    out = io.StringIO()
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    result = runner.run(test, out=out.write)
    assert result.failed == 0, out.getvalue()
    assert result.attempted == len(test.examples)


def test_a_wrong_example_fails():
    """The runner above tells a failing example: a docstring whose output is wrong."""
    def wrong():
        """
        >>> 1 + 1
        3
        """
    (test,) = doctest.DocTestFinder(recurse=False).find(wrong, "wrong", globs={})
    result = doctest.DocTestRunner().run(test, out=lambda _: None)
    assert result.failed == 1
