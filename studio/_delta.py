"""Previews sent as the rectangle that changed since a picture the page already holds.

While `a` or a light is dragged, only the layer's part of the picture changes
(a quarter of it for the bottle at 1224x817); the rest is the background, the
same code for code. The page says which picture it holds (``base``, the id of
the last preview it received); the server keeps the exact 8-bit codes of the
last few previews it sent to the last few clients, and answers with the
smallest rectangle holding every pixel whose code differs from that picture.
Outside the rectangle the page's picture is, by construction, a picture of the
very codes the new one has there; the page draws the rectangle only onto the
picture it was cut against (``studio/static/app.js``), else it asks for a
whole one.

Memory: at most :data:`CLIENTS` clients x :data:`FRAMES` previews (each at
most ``--preview-pixels`` x 3 bytes), kept only for clients that ask for parts.
"""

import collections
import threading

import cv2
import numpy as np

#: Clients whose last previews are kept (least recently seen forgotten first).
CLIENTS = 4
#: Previews kept per client (the page pipelines at most two).
FRAMES = 3


def changed_rect(old, new):
    """(x, y, width, height) of the smallest rectangle holding every pixel where `new` differs from `old`.

    Both are (H, W, C) uint8 of one shape; (0, 0, 0, 0) if they are equal.
    ~0.7 ms a megapixel (OpenCV).

    Examples
    --------
    >>> old = np.zeros((4, 6, 3), np.uint8)
    >>> new = old.copy(); new[1, 2, 2] = 7; new[2, 4, 0] = 1
    >>> changed_rect(old, new)
    (2, 1, 3, 2)
    >>> changed_rect(old, old)
    (0, 0, 0, 0)
    """
    h, w, ch = new.shape
    mask = cv2.compare(old.reshape(h, w * ch), new.reshape(h, w * ch), cv2.CMP_NE)
    x, y, bw, bh = cv2.boundingRect(mask)  # x counts bytes: ch per pixel
    if bw == 0:
        return 0, 0, 0, 0
    x0, x1 = x // ch, (x + bw - 1) // ch + 1
    return x0, y, x1 - x0, bh


class Frames:
    """The exact codes of the last previews sent to the last few clients."""

    def __init__(self, clients=CLIENTS, frames=FRAMES):
        self.clients, self.frames = int(clients), int(frames)
        self._lock = threading.Lock()
        self._sent = collections.OrderedDict()  # client -> OrderedDict(id -> codes)

    def get(self, client, frame_id):
        """The codes sent to `client` as picture `frame_id`, or None if not kept."""
        with self._lock:
            return self._sent.get(client, {}).get(frame_id)

    def put(self, client, frame_id, codes):
        """Remember that `codes` went to `client` as picture `frame_id`."""
        with self._lock:
            sent = self._sent.setdefault(client, collections.OrderedDict())
            self._sent.move_to_end(client)
            sent[frame_id] = codes
            while len(sent) > self.frames:
                sent.popitem(last=False)
            while len(self._sent) > self.clients:
                self._sent.popitem(last=False)

    def part(self, client, base, frame_id, codes):
        """The rectangle of `codes` to send when the client holds picture `base` (None: send it whole).

        Remembers `codes` as picture `frame_id` either way.
        """
        old = None if base is None else self.get(client, base)
        self.put(client, frame_id, codes)
        if old is None or old.shape != codes.shape:
            return None
        return changed_rect(old, codes)
