"""Hostile paint-program files (issue 15 item 2): .ora archives and a PSD header, made on the fly.

Appended to hostile_inputs.CASES: each goes to shapecomp as SHAPE (a few also to sketch2shapemap, and as
shapecomp's -b), and must end in exit 2 with one line and nothing written. The reader sizes everything before
decoding it (tools/paintfiles.py): the canvas from stack.xml, each layer from its PNG header, each zip member
against what its header allows; stack.xml without DTDs or entities, finite numbers, groups at most 32 deep.
"""

import struct
import zipfile
import zlib

from hostile_inputs import _shape, png_header

_TINY = png_header(4, 4, depth=8, color=6, idat=zlib.compress(bytes(4 * 17)))


def _stack(w=4, h=4, attrs=""):
    return (f'<image w="{w}" h="{h}"><stack><layer name="shape" src="data/a.png" {attrs}/>'
            '<layer name="background" src="data/a.png"/></stack></image>')


def _ora(xml, members=None):
    """make_input for an .ora holding `xml` as stack.xml and `members` (default: one tiny PNG)."""
    members = {"data/a.png": _TINY} if members is None else members

    def make(tmp_path):
        path = tmp_path / "bomb.ora"
        with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.writestr("mimetype", "image/openraster")
            zf.writestr("stack.xml", xml)
            for name, data in members.items():
                zf.writestr(name, data)
        return {"bomb": path, "shape": _shape(tmp_path)}
    return make


def _psd(width, height, depth=16):
    """make_input for a PSD whose header claims `width` x `height` (its sections are empty)."""
    def make(tmp_path):
        path = tmp_path / "bomb.psd"
        path.write_bytes(b"8BPS" + struct.pack(">H6xHIIHH", 1, 3, height, width, depth, 3)
                         + struct.pack(">I", 0) * 3 + struct.pack(">H", 0))
        return {"bomb": path, "shape": _shape(tmp_path)}
    return make


_ORA = {
    # issue 15's 20000² 16-bit layer (15.7 GB, 124 s before): over the 2^28 cap
    "ora_layer_header_20000x20000_16bit": _ora(_stack(100, 100), {"data/a.png": png_header(20000, 20000, depth=16,
                                                                                         color=6)}),
    "ora_member_inflates_past_its_png": _ora(_stack(), {"data/a.png": _TINY + bytes(64 << 20)}),
    "ora_canvas_100000x100000": _ora(_stack(100000, 100000)),
    "ora_negative_width": _ora(_stack(-4, 4)),
    "ora_zero_height": _ora(_stack(4, 0)),
    "ora_width_not_a_number": _ora(_stack("wide", 4)),
    "ora_infinite_offset": _ora(_stack(attrs='x="inf"')),
    "ora_offset_1e300": _ora(_stack(attrs='y="1e300"')),
    "ora_nan_opacity": _ora(_stack(attrs='opacity="nan"')),
    "ora_5000_nested_stacks": _ora('<image w="4" h="4">' + "<stack>" * 5000 + "</stack>" * 5000 + "</image>"),
    "ora_entity_expansion": _ora('<?xml version="1.0"?><!DOCTYPE i [<!ENTITY a "aaaaaaaaaa"><!ENTITY b '
                                 '"&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">]><image w="4" h="4" name="&b;"/>'),
    "ora_external_entity": _ora('<?xml version="1.0"?><!DOCTYPE i [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
                                '<image w="4" h="4"><stack><layer name="&x;" src="data/a.png"/></stack></image>'),
    "ora_stack_xml_5mb": _ora('<image w="4" h="4">' + " " * (5 << 20) + "</image>"),
    "ora_broken_xml": _ora("<image w='4' h='4'><stack>"),
    "ora_layer_not_a_png": _ora(_stack(), {"data/a.png": b"GIF89a" + bytes(100)}),
    "ora_missing_member": _ora(_stack(), {"data/b.png": _TINY}),
}

PAINT_CASES = [(name, make, ["shapecomp", "{bomb}", "-o", "{out}", "-q"]) for name, make in _ORA.items()]
PAINT_CASES += [
    ("ora_layer_header_20000x20000_sketch2shapemap", _ORA["ora_layer_header_20000x20000_16bit"],
     ["sketch2shapemap", "{bomb}", "-o", "{out}", "-q"]),
    ("ora_canvas_100000x100000_as_background", _ORA["ora_canvas_100000x100000"],
     ["shapecomp", "{shape}", "-b", "{bomb}", "-o", "{out}", "-q"]),
    ("ora_layer_header_20000x20000_normal2shapemap", _ORA["ora_layer_header_20000x20000_16bit"],
     ["normal2shapemap", "{bomb}", "-o", "{out}", "-q"]),
    ("psd_canvas_30000x30000", _psd(30000, 30000), ["shapecomp", "{bomb}", "-o", "{out}", "-q"]),
]
