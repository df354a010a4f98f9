"""Reading meshes: every format trimesh reads, scenes flattened with their transforms."""

import os
from pathlib import Path

import numpy as np

from ...render import ShapemapError


def load_mesh(mesh_or_path):
    """Return one triangle mesh from a path, a ``trimesh.Trimesh`` or a ``trimesh.Scene``.

    Parameters
    ----------
    mesh_or_path : str, os.PathLike, trimesh.Trimesh or trimesh.Scene
        A file in any format trimesh reads (OBJ, PLY, STL, OFF, GLB/glTF, ...).
        A scene with several meshes is flattened: each mesh is moved by its
        node's transform and all are concatenated; points and paths are dropped.

    Returns
    -------
    mesh : trimesh.Trimesh
        Finite vertices, at least one face. A Trimesh passed in is returned as
        it is (not copied).

    Raises
    ------
    ShapemapError
        Missing, unreadable, empty or unknown-format files, NaN or infinite vertices.
    OSError
        A path that does not exist.

    Examples
    --------
    >>> import trimesh
    >>> load_mesh(trimesh.creation.box()).faces.shape
    (12, 3)
    """
    import trimesh

    if isinstance(mesh_or_path, (str, os.PathLike)):
        mesh = _read(Path(mesh_or_path))
        name = str(mesh_or_path)
    else:
        mesh = mesh_or_path
        name = "the mesh"
    if isinstance(mesh, trimesh.Scene):
        parts = [g for g in mesh.dump() if isinstance(g, trimesh.Trimesh) and len(g.faces)]
        if not parts:
            raise ShapemapError(f"{name}: the scene holds no triangle mesh")
        mesh = parts[0] if len(parts) == 1 else trimesh.util.concatenate(parts)
    if not isinstance(mesh, trimesh.Trimesh):
        raise ShapemapError(f"{name}: expected a triangle mesh; got {type(mesh).__name__}")
    if len(mesh.faces) == 0:
        raise ShapemapError(f"{name}: the mesh has no faces")
    if not np.isfinite(mesh.vertices).all():
        raise ShapemapError(f"{name}: the mesh has NaN or infinite vertices")
    return mesh


def _read(path):
    import trimesh

    if not path.exists():
        raise ShapemapError(f"{path}: no such file")
    if path.is_dir():
        raise ShapemapError(f"{path}: is a folder, not a mesh file")
    kind = "".join(path.suffixes[-1:]).lower().lstrip(".")
    formats = sorted(f for f in trimesh.available_formats() if "." not in f and f not in ("xyz", "dxf"))
    if kind not in formats:
        raise ShapemapError(f"{path}: unknown mesh format {kind or '(no suffix)'!r}; "
                            f"supported: {', '.join(formats)}")
    try:
        scene = trimesh.load(str(path), force="scene", process=False)
    except Exception as exc:  # parsers raise anything on corrupt input
        first = (str(exc).splitlines() or [type(exc).__name__])[0]
        if isinstance(exc, ImportError):  # trimesh guesses a corrupt file's text encoding with an
            first = f"not a valid {kind.upper()} file"  # optional module (charset_normalizer)
        raise ShapemapError(f"{path}: cannot read the mesh ({first})") from exc
    # trimesh's processing would silently drop NaN vertices: check before it runs
    for geom in scene.geometry.values():
        if isinstance(geom, trimesh.Trimesh):
            if not np.isfinite(geom.vertices).all():
                raise ShapemapError(f"{path}: the mesh has NaN or infinite vertices")
            geom.process()  # merge duplicate vertices so smooth normals are shared
    return scene
