"""Connections for the studio's HTTP server: a bounded worker pool, idle connections parked, timeouts.

The standard library's ``ThreadingHTTPServer`` starts a thread per connection
and keeps it for the connection's life, with a listen backlog of 5 and no
timeout: 200 clients at once saw connection resets, and idle connections held
threads for good (issue 15). :class:`PooledHTTPServer` instead

- listens with a backlog of :data:`BACKLOG`;
- hands a connection to one of a fixed number of worker threads only when a
  request's bytes have arrived; before its first request and between requests a connection waits
  in one selector on the main thread (no thread), for at most
  :data:`IDLE_TIMEOUT` seconds, and at most :data:`MAX_IDLE` of them (the
  oldest is closed first);
- stops accepting while :data:`MAX_QUEUED` connections wait for a worker (the
  kernel's backlog holds the rest);
- gives every read and write of a request :data:`IO_TIMEOUT` seconds;
- closes a connection quietly when its client goes away (no traceback);
- sends without Nagle's delay (``TCP_NODELAY``): an answer is headers, then
  body, and a small body (a preview's part) otherwise waited ~40 ms for the
  client's delayed ACK of the headers.
"""

import collections
import errno
import queue
import selectors
import socket
import socketserver
import sys
import threading
import time

#: listen() backlog: 200 clients connecting at once must not be reset.
BACKLOG = 1024
#: Seconds a request may take to send its next bytes or to take ours.
IO_TIMEOUT = 20.0
#: Seconds a keep-alive connection may stay idle between requests.
IDLE_TIMEOUT = 60.0
#: Idle keep-alive connections kept at most (the oldest is closed beyond).
MAX_IDLE = 256
#: Connections waiting for a worker before the server stops accepting for a while.
MAX_QUEUED = 512
#: HTTP worker threads (renders are bounded separately, by the studio's render workers).
HTTP_WORKERS = 16


def buffered(handler):
    """True if the handler's reader already holds bytes of a next request (a pipelining client)."""
    sock = handler.connection
    try:
        sock.setblocking(False)
        return bool(handler.rfile.peek(1))
    except OSError:
        return False
    finally:
        try:
            sock.settimeout(handler.timeout)
        except OSError:
            pass


class PooledHTTPServer(socketserver.TCPServer):
    """A TCP server whose handler serves one request per call, from a fixed pool of threads.

    The handler class must serve requests while ``not close_connection and
    buffered(handler)`` and leave the rest to the server (see ``_server._Handler.handle``).
    """

    request_queue_size = BACKLOG
    allow_reuse_address = True

    def __init__(self, address, handler, *, workers=HTTP_WORKERS, family=socket.AF_INET):
        self.address_family = family
        self._threads = []
        self._wake_r = self._wake_w = None
        super().__init__(address, handler)  # binds and listens (a bad address raises here)
        self._jobs = queue.Queue()
        self._stop = threading.Event()
        self._stopped = threading.Event()
        self._stopped.set()
        self._lock = threading.Lock()
        self._parked = collections.deque()
        self._queued = 0
        self._starved_said = False
        self._wake_r, self._wake_w = socket.socketpair()
        self._wake_r.setblocking(False)
        self._threads = [threading.Thread(target=self._worker, daemon=True, name=f"shapestudio-http-{k}")
                         for k in range(workers)]
        for t in self._threads:
            t.start()

    # -- the worker pool -------------------------------------------------------------
    def _worker(self):
        while True:
            job = self._jobs.get()
            if job is None:
                return
            sock, addr = job
            with self._lock:
                self._queued -= 1
            keep = False
            try:
                sock.settimeout(IO_TIMEOUT)
                handler = self.RequestHandlerClass(sock, addr, self)
                keep = not handler.close_connection
            except OSError:  # the client went away or timed out: nothing to tell anyone
                pass
            except Exception:  # a bug in the handler: say so once, keep serving
                self.handle_error(sock, addr)
            if keep and not self._stop.is_set():
                self._parked.append((sock, addr))
            else:
                self.shutdown_request(sock)
            self._wake()

    def _wake(self):
        try:
            self._wake_w.send(b"\0")
        except OSError:
            pass

    def _submit(self, sock, addr):
        with self._lock:
            self._queued += 1
        self._jobs.put((sock, addr))

    # -- the loop ----------------------------------------------------------------
    def serve_forever(self, poll_interval=0.5):
        """Accept connections and watch idle ones until :meth:`shutdown`."""
        self._stopped.clear()
        idle = collections.OrderedDict()  # sock -> (addr, deadline), oldest first
        self.socket.setblocking(False)
        listening = True
        try:
            with selectors.DefaultSelector() as sel:
                sel.register(self.socket, selectors.EVENT_READ, "listen")
                sel.register(self._wake_r, selectors.EVENT_READ, "wake")
                while not self._stop.is_set():
                    now = time.monotonic()
                    wait = poll_interval
                    if idle:
                        wait = max(0.0, min(wait, next(iter(idle.values()))[1] - now))
                    for key, _ in sel.select(wait):
                        if key.data == "listen":  # new connections wait like idle ones for their first bytes
                            accepted, starved = self._accept_all()
                            self._parked.extend(accepted)
                            if starved and idle:  # out of file descriptors: the oldest idle connection makes room
                                sock, _ = idle.popitem(last=False)
                                sel.unregister(sock)
                                self.shutdown_request(sock)
                        elif key.data == "wake":
                            try:
                                while self._wake_r.recv(4096):
                                    pass
                            except OSError:
                                pass
                        else:  # an idle connection has bytes (or its end): serve it
                            sel.unregister(key.fileobj)
                            addr, _ = idle.pop(key.fileobj)
                            self._submit(key.fileobj, addr)
                    while self._parked:
                        sock, addr = self._parked.popleft()
                        try:
                            sel.register(sock, selectors.EVENT_READ, "idle")
                        except (ValueError, OSError):
                            self.shutdown_request(sock)
                            continue
                        idle[sock] = (addr, time.monotonic() + IDLE_TIMEOUT)
                    now = time.monotonic()
                    while idle and (len(idle) > MAX_IDLE or next(iter(idle.values()))[1] <= now):
                        sock, _ = idle.popitem(last=False)
                        sel.unregister(sock)
                        self.shutdown_request(sock)
                    with self._lock:
                        full = self._queued >= MAX_QUEUED
                    if full and listening:
                        sel.unregister(self.socket)
                        listening = False
                    elif not full and not listening:
                        sel.register(self.socket, selectors.EVENT_READ, "listen")
                        listening = True
        finally:
            for sock in list(idle):
                self.shutdown_request(sock)
            self._stopped.set()

    def _accept_all(self):
        """(accepted (sock, addr) list, starved): starved when out of file descriptors or memory."""
        accepted = []
        for _ in range(256):
            try:
                sock, addr = self.socket.accept()
            except (BlockingIOError, InterruptedError):
                break
            except OSError as exc:
                if exc.errno in (errno.EMFILE, errno.ENFILE, errno.ENOBUFS, errno.ENOMEM):
                    if not self._starved_said:
                        print(f"shapestudio: out of connections ({exc.strerror}); closing idle ones",
                              file=sys.stderr, flush=True)
                        self._starved_said = True
                    if not accepted:
                        time.sleep(0.01)  # nothing idle to close, maybe: do not spin
                    return accepted, True
                break
            sock.setblocking(True)
            try:  # headers and body are two writes: without this, a small body waits ~40 ms for
                sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)  # the client's delayed ACK (Nagle)
            except OSError:
                pass
            accepted.append((sock, addr))
        return accepted, False

    def shutdown(self):
        """Stop :meth:`serve_forever` and wait for it to return."""
        self._stop.set()
        self._wake()
        self._stopped.wait()

    def server_close(self):
        super().server_close()
        for _ in self._threads:
            self._jobs.put(None)
        while self._threads and self._parked:
            self.shutdown_request(self._parked.popleft()[0])
        for end in (self._wake_r, self._wake_w):
            if end is not None:
                end.close()

    def handle_error(self, request, client_address):
        import traceback

        print(f"shapestudio: internal error serving {client_address}:", file=sys.stderr)
        traceback.print_exc()
