"""Run by Krita (``kritarunner -s export16 -f main IN OUT``): open IN, make the document 16-bit, export OUT.

Krita opens an .ora into an 8-bit document whatever its layers' depth; converting the document to 16
bits (Image > Convert Image Color Space) keeps the 16-bit layers' depth in its picture.
"""

from krita import InfoObject, Krita


def main(args):
    src, out = args
    doc = Krita.instance().openDocument(src)
    doc.setBatchmode(True)
    print("opened", doc.colorModel(), doc.colorDepth(), doc.colorProfile())
    doc.setColorSpace("RGBA", "U16", doc.colorProfile())
    doc.refreshProjection()
    doc.waitForDone()
    if doc.exportImage(out, InfoObject()):
        print("saved", out, doc.colorDepth())
    doc.close()
