"""shapemaps: reflections and refractions for 2D artists, from one image.

The one import name of the toolkit. Its parts, each a subpackage:

- :mod:`shapemaps.render`: the shape-map format and the compositing renderer;
- :mod:`shapemaps.authoring`: every way to make a shape map (meshes, sketches,
  photographs, normal maps), in the format ``render`` defines;
- :mod:`shapemaps.studio`: the live compositing page, on top of ``render``;
- :mod:`shapemaps.tools`: the commands and their plumbing (batches, paint-program
  files, sequences, previews), above all three.

In the repository the four are top-level folders; setuptools' ``package-dir``
installs them under this name (see ``pyproject.toml``).

Examples
--------
>>> import shapemaps.render as render
>>> render.ShapeMap.__module__
'shapemaps.render._format'
"""

__version__ = "0.2.0"
