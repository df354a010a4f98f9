"""``shapemaps.render`` as it is at another git revision, importable beside the working one.

For A/B timings in one process (the machine is shared: the old and the new
code must run interleaved on the same inputs, not in two runs minutes apart):

    from _revision import render_at
    old = render_at("main")          # a module: old.Compositor, old.height_from_field, ...

The revision's ``render/`` folder is extracted by ``git archive`` into a
temporary directory as the package ``shapemaps_at_<sha>.render`` (the render
package imports nothing outside itself), removed when the process ends.
"""

import atexit
import importlib
import io
import os
import shutil
import subprocess
import sys
import tarfile
import tempfile

_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def render_at(ref):
    """Import ``render/`` of git revision `ref` (a branch, tag or commit) and return the module."""
    sha = subprocess.run(["git", "-C", _ROOT, "rev-parse", "--verify", f"{ref}^{{commit}}"], check=True,
                         capture_output=True, text=True).stdout.strip()
    name = f"shapemaps_at_{sha[:10]}"
    if name not in sys.modules:
        dest = tempfile.mkdtemp(prefix=name + "-")
        atexit.register(shutil.rmtree, dest, ignore_errors=True)
        archive = subprocess.run(["git", "-C", _ROOT, "archive", "--format=tar", sha, "render"], check=True,
                                 capture_output=True).stdout
        pkg = os.path.join(dest, name)
        os.makedirs(pkg)
        open(os.path.join(pkg, "__init__.py"), "w").close()
        with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
            tar.extractall(pkg, filter="data")
        sys.path.insert(0, dest)
    module = importlib.import_module(f"{name}.render")
    module.REVISION = f"{ref} ({sha[:10]})"
    return module
