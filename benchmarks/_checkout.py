"""Another checkout of the repository as an importable package, for like-for-like timings."""

import tempfile
from pathlib import Path


def checkout_tree(root, name="shapemaps"):
    """A temporary folder holding the package `name` made of the checkout `root`'s render/,
    authoring/, studio/ and tools/ (as pyproject's package-dir maps them); put it on
    sys.path or PYTHONPATH (and run from elsewhere than a repository) to import it."""
    root = Path(root).resolve()
    tree = Path(tempfile.mkdtemp(prefix="shapemaps-ref-"))
    pkg = tree / name
    pkg.mkdir()
    (pkg / "__init__.py").write_text((root / "shapemaps" / "__init__.py").read_text())
    for sub in ("render", "authoring", "studio", "tools"):
        (pkg / sub).symlink_to(root / sub)
    return tree
