"""Run by Krita (``kritarunner -s build_painting -f main SPEC.json``): build a layered document and save it.

SPEC holds the canvas ``size``, the ``depth`` ("U8" or "U16"), the ``layers`` top first (``name``, ``raw``:
a file of BGRA pixels as Krita stores them, ``x``, ``y``, ``w``, ``h``, ``opacity`` 0-255, ``visible``,
``group``: a group name or null) and ``outputs`` (paths; Krita picks the format by suffix). It prints
``saved PATH`` for each file written.
"""

import json

from krita import InfoObject, Krita


def main(args):
    spec = json.load(open(args[0] if isinstance(args, (list, tuple)) else args))
    app = Krita.instance()
    w, h = spec["size"]
    # sRGB as Krita names its own (an empty name gives a linear profile at 16 bits)
    doc = app.createDocument(w, h, "painting", "RGBA", spec["depth"], "sRGB-elle-V2-srgbtrc.icc", 72.0)
    doc.setBatchmode(True)
    root = doc.rootNode()
    for node in root.childNodes():
        node.remove()
    groups, below = {}, {}  # group name -> node; parent key (None: the root) -> the node last added there
    for layer in reversed(spec["layers"]):  # bottom first: each goes above the one before
        node = doc.createNode(layer["name"], "paintlayer")
        parent, key = root, None
        if layer["group"]:
            key = layer["group"]
            if key not in groups:
                group = doc.createNode(key, "grouplayer")
                root.addChildNode(group, below.get(None))
                below[None] = groups[key] = group
            parent = groups[key]
        parent.addChildNode(node, below.get(key))
        below[key] = node
        with open(layer["raw"], "rb") as fh:
            node.setPixelData(fh.read(), layer["x"], layer["y"], layer["w"], layer["h"])
        node.setOpacity(layer["opacity"])
        node.setVisible(layer["visible"])
    doc.refreshProjection()
    doc.waitForDone()
    for path in spec["outputs"]:
        if doc.exportImage(path, InfoObject()):
            print("saved", path)
    doc.close()
