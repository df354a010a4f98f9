"""Every docstring example of the installed package, run as a test (one per module).

The examples are collected from ``shapemaps.*`` by import name, not from the
repository's folders, so they exercise the package as a user imports it.
"""

import doctest
import importlib
import pkgutil

import pytest

import shapemaps

MODULES = sorted(m.name for m in pkgutil.walk_packages(shapemaps.__path__, "shapemaps.")
                 if not m.name.endswith("__main__"))
# walk_packages only descends into subpackages it can find through __path__;
# the four wings are mapped there by setuptools' package-dir.
for wing in ("render", "authoring", "studio", "tools"):
    pkg = importlib.import_module(f"shapemaps.{wing}")
    MODULES += [m.name for m in pkgutil.walk_packages(pkg.__path__, f"shapemaps.{wing}.")]
    MODULES.append(f"shapemaps.{wing}")
MODULES = sorted(set(MODULES))


def test_every_wing_is_found():
    assert {"shapemaps.render._composite", "shapemaps.authoring.sketch._solve",
            "shapemaps.studio._session", "shapemaps.tools.shapecomp"} <= set(MODULES)


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    module = importlib.import_module(name)
    finder = doctest.DocTestFinder(exclude_empty=True)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    for test in finder.find(module, name):
        runner.run(test)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples failed in {name}"
