"""The watcher's live page: the latest image, status, error overlay and heatmap, on 127.0.0.1.

The page holds one server-sent-events stream (``/events``); each event carries the
state's sequence number, and the page swaps the images' ``src`` to ``?seq=N`` URLs,
so it never reloads itself.
"""

from __future__ import annotations

import json
import sys
import threading
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

from ..errors import UsageError

PAGE = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>wgshade watch</title>
<style>
 body { font: 14px/1.4 monospace; background: #222; color: #ddd; margin: 1em; }
 #view { position: relative; display: inline-block; }
 #view img { image-rendering: pixelated; min-width: 256px; background: #000; }
 #error { display: none; position: absolute; inset: 0; background: rgba(90, 0, 0, 0.88); color: #fff;
          white-space: pre-wrap; padding: 1em; overflow: auto; }
 #error.shown { display: block; }
 #status { white-space: pre-wrap; }
 figure { display: inline-block; margin: 0 1em 0 0; vertical-align: top; max-width: 320px; }
</style></head>
<body>
<figure><div id="view"><img id="image" alt="latest render"><div id="error"></div></div>
<figcaption>latest good render</figcaption></figure>
<figure><img id="heatmap" alt="error / budget"><figcaption>error / budget: black exact,
blue&rarr;white within budget (log 1e-4..1), red over</figcaption></figure>
<p id="status">waiting for the first render&hellip;</p>
<script>
const es = new EventSource("/events");
es.onmessage = (ev) => {
  const s = JSON.parse(ev.data);
  document.body.dataset.seq = s.seq;
  document.getElementById("status").textContent = s.status;
  const err = document.getElementById("error");
  err.textContent = s.error;
  err.classList.toggle("shown", s.error !== "");
  if (s.image_seq > 0) {
    const img = document.getElementById("image");
    if (img.dataset.seq !== String(s.image_seq)) {
      img.dataset.seq = s.image_seq;
      img.src = "/image.png?seq=" + s.image_seq;
      document.getElementById("heatmap").src = "/heatmap.png?seq=" + s.image_seq;
    }
  }
};
</script>
</body></html>
"""


class LiveState:
    """What the page shows; updated by the watcher, read by the server threads."""

    def __init__(self):
        self._cond = threading.Condition()
        self.seq = 0  # bumps on every update
        self.image_seq = 0  # bumps when the image changes
        self.png = b""
        self.heatmap = b""
        self.status = ""
        self.error = ""
        self.closed = False

    def update(self, *, status: str | None = None, error: str | None = None, png: bytes | None = None,
               heatmap: bytes | None = None) -> None:
        with self._cond:
            if png:
                self.png, self.heatmap, self.image_seq = png, heatmap or b"", self.image_seq + 1
            if status is not None:
                self.status = status
            if error is not None:
                self.error = error
            self.seq += 1
            self._cond.notify_all()

    def close(self) -> None:
        with self._cond:
            self.closed = True
            self._cond.notify_all()

    def snapshot(self) -> dict:
        return {"seq": self.seq, "image_seq": self.image_seq, "status": self.status, "error": self.error}

    def wait_newer(self, seq: int, timeout: float) -> dict | None:
        """The state once its seq passes ``seq`` (None on timeout or close)."""
        with self._cond:
            self._cond.wait_for(lambda: self.seq > seq or self.closed, timeout)
            return None if self.closed or self.seq <= seq else self.snapshot()


# At most this many pages hold an event stream at once (each holds a thread); more get 503
# and their EventSource retries. All connections together are capped at MAX_CONNECTIONS, and
# one that sends nothing for TIMEOUT seconds is dropped.
MAX_STREAMS = 8
MAX_CONNECTIONS = 32
TIMEOUT = 10.0


class _Handler(BaseHTTPRequestHandler):
    state: LiveState  # set on the subclass per server
    streams: threading.BoundedSemaphore
    timeout = TIMEOUT

    def log_message(self, *args):  # the terminal is the watcher's status lines
        pass

    def _host_allowed(self) -> bool:
        """Only the names the server is reached by on this machine: a page elsewhere that
        rebinds its own name to 127.0.0.1 (DNS rebinding) sends its own name as Host."""
        port = self.server.server_address[1]
        return self.headers.get("Host", "") in (f"127.0.0.1:{port}", f"localhost:{port}")

    def _send(self, body: bytes, ctype: str) -> None:
        self.send_response(HTTPStatus.OK)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        self.wfile.write(body)

    def do_GET(self):
        if not self._host_allowed():
            self.send_error(HTTPStatus.FORBIDDEN, "only 127.0.0.1 and localhost")
            return
        path = self.path.split("?", 1)[0]
        if path == "/":
            self._send(PAGE.encode("utf-8"), "text/html; charset=utf-8")
        elif path in ("/image.png", "/heatmap.png"):
            body = self.state.png if path == "/image.png" else self.state.heatmap
            if not body:
                self.send_error(HTTPStatus.NOT_FOUND, "no image yet")
            else:
                self._send(body, "image/png")
        elif path == "/events":
            if not self.streams.acquire(blocking=False):
                self.send_response(HTTPStatus.SERVICE_UNAVAILABLE)
                self.send_header("Retry-After", "5")
                self.send_header("Content-Length", "0")
                self.end_headers()
                return
            try:
                self._events()
            finally:
                self.streams.release()
        else:
            self.send_error(HTTPStatus.NOT_FOUND)

    def _events(self):
        self.send_response(HTTPStatus.OK)
        self.send_header("Content-Type", "text/event-stream")
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        seq = -1
        try:
            while not self.state.closed:
                snap = self.state.wait_newer(seq, timeout=10.0)
                if snap is None:
                    self.wfile.write(b": keep-alive\n\n")  # also notices a closed page
                else:
                    seq = snap["seq"]
                    self.wfile.write(f"data: {json.dumps(snap)}\n\n".encode("utf-8"))
                self.wfile.flush()
        except (BrokenPipeError, ConnectionResetError, TimeoutError):
            pass


class _BoundedServer(ThreadingHTTPServer):
    """A thread per connection, at most MAX_CONNECTIONS of them: past that a connection is
    closed at once instead of starting another thread."""

    daemon_threads = True
    request_queue_size = 64  # socketserver's 5 made connections past it wait for a SYN retry (1 s)

    def __init__(self, *args, **kwargs):
        self.slots = threading.BoundedSemaphore(MAX_CONNECTIONS)
        super().__init__(*args, **kwargs)

    def process_request(self, request, client_address):
        if not self.slots.acquire(blocking=False):
            self.shutdown_request(request)
            return
        try:
            super().process_request(request, client_address)
        except Exception:
            self.slots.release()
            raise

    def process_request_thread(self, request, client_address):
        try:
            super().process_request_thread(request, client_address)
        finally:
            self.slots.release()

    def handle_error(self, request, client_address):
        """A page that goes away mid-answer (a reload, a closed tab) is no fault: say nothing.
        socketserver would print a traceback into the watcher's terminal."""
        if isinstance(sys.exc_info()[1], (ConnectionError, TimeoutError)):
            return
        super().handle_error(request, client_address)


class LiveServer:
    """An HTTP server on 127.0.0.1 only, in daemon threads, answering only requests whose
    ``Host`` is ``127.0.0.1:PORT`` or ``localhost:PORT`` (403 otherwise).

    Raises
    ------
    UsageError
        The port cannot be bound (in use, or privileged).
    """

    def __init__(self, state: LiveState, port: int):
        handler = type("Handler", (_Handler,), {"state": state, "streams": threading.BoundedSemaphore(MAX_STREAMS)})
        try:
            self.httpd = _BoundedServer(("127.0.0.1", port), handler)
        except OSError as e:
            raise UsageError(f"cannot listen on 127.0.0.1:{port}: {e.strerror or e}", option="--serve",
                             command="watch") from None
        self.state = state
        self.port = self.httpd.server_address[1]
        self._thread = threading.Thread(target=self.httpd.serve_forever, name="wgshade-serve", daemon=True)
        self._thread.start()

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}/"

    def close(self) -> None:
        self.state.close()
        self.httpd.shutdown()
        self.httpd.server_close()
