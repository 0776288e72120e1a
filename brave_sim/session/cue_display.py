"""The calibration's cues on a local web page (fixation, arrows, rest, a countdown, a tone), as
BCI2000, the OpenBCI GUI or PsychoPy show them: a CalibrationObserver serving
brave_sim/session/cue_page/ from a thread (stdlib http.server, Server-Sent Events).

Timing. The page does not wait for a message to show a cue: `on_start` sends the whole schedule
(times on this server's monotonic clock), the page learns its offset to that clock from a few
round trips (the one with the shortest round trip wins) and shows each cue at its time on its
own clock; the live cue messages only back it up. For each countdown digit, cue, rest and the
end the page posts what it showed and when (the animation frame that painted it, on the server's clock), so
`acks` holds each display's latency against its scheduled time. Wall time only: on simulated
time the recording runs in a burst and the page would fall behind at once.
"""
from __future__ import annotations

import json
import queue
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources

from brave_sim.errors import BraveError
from brave_sim.session.clock_link import ClockLink

_FILES = {"/": ("index.html", "text/html; charset=utf-8"),
          "/index.html": ("index.html", "text/html; charset=utf-8"),
          "/cue.js": ("cue.js", "text/javascript; charset=utf-8"),
          "/cue.css": ("cue.css", "text/css; charset=utf-8")}


class WebCueDisplay:
    """Serve the cue page at `url` (127.0.0.1, `port` 0: any free one) until `close()`."""

    def __init__(self, port: int = 0, host: str = "127.0.0.1", log=None):
        self.log = log or (lambda message: None)
        self.link = ClockLink(time.monotonic)
        self.acks: list[dict] = []          # what the page showed, with its latency
        self._clients: list[queue.Queue] = []
        self._lock = threading.Lock()
        self._state: list[dict] = []        # the current session's messages, for a late page
        self._session = self._cue_index = 0
        self._start_offset = 0.0
        self._ready = threading.Event()
        try:
            self._server = ThreadingHTTPServer((host, port), _handler(self))
        except OSError as exc:
            raise BraveError(f"the cue display cannot listen on {host}:{port} ({exc.strerror}).")
        self._server.daemon_threads = True
        self.url = f"http://{host}:{self._server.server_address[1]}/"
        self._thread = threading.Thread(target=self._server.serve_forever, name="cue-display",
                                        daemon=True)
        self._thread.start()

    # ------------------------------------------------------------ the page
    def wait_for_page(self, timeout: float) -> bool:
        """True once a page has connected and synchronised its clock (within `timeout` s)."""
        return self._ready.wait(timeout)

    def _send(self, message: dict, keep: bool = True) -> None:
        with self._lock:
            if keep:
                self._state.append(message)
            for q in self._clients:
                q.put(message)

    def _ack(self, body: dict) -> None:
        if body.get("kind") == "ready":
            self._ready.set()
            return
        received = time.monotonic()
        row = {k: body.get(k) for k in ("session", "kind", "index", "label", "digit", "tone", "text",
                                      "due_on_arrival")}
        # the schedule went out with the offset known at on_start; the display is placed with
        # the best one known now (so a start that came late shows up as latency, not hidden)
        row["scheduled_s"] = float(body["scheduled"]) - self._start_offset
        row["shown_s"] = self.link.from_ref(float(body["shown"]))
        row["latency_s"] = row["shown_s"] - row["scheduled_s"]
        row["ack_delay_s"] = received - float(body["shown"])
        row["sync_rtt_s"] = body.get("rtt")
        with self._lock:
            self.acks.append(row)

    # ------------------------------------------------------------ CalibrationObserver
    def on_start(self, *, ch_names, sfreq, trials, trial_s, rest_s, t_start) -> None:
        self.link.seen(t_start)
        to_ref, self._start_offset = self.link.to_ref, self.link.offset
        self._session += 1
        self._cue_index = 0
        cues = [{"index": i, "label": str(label), "t": to_ref(t_start + onset),
                 "end": to_ref(t_start + onset + trial_s)} for i, (onset, label) in enumerate(trials)]
        with self._lock:
            self._state = []
        self._send({"type": "start", "session": self._session, "t_start": to_ref(t_start),
                    "trial_s": trial_s, "rest_s": rest_s, "cues": cues})

    def on_cue(self, t: float, label: str, duration_s: float) -> None:
        self.link.seen(t)
        self._send({"type": "cue", "session": self._session, "index": self._cue_index,
                    "label": str(label), "t": self.link.to_ref(t)}, keep=False)
        self._cue_index += 1

    def on_rest(self, t: float) -> None:
        self.link.seen(t)

    def on_end(self, t: float) -> None:
        self.link.seen(t)
        self._send({"type": "end", "session": self._session, "t": self.link.to_ref(t)})
        shown = [a for a in self.cue_acks() if a["session"] == self._session]
        timed = [a for a in shown if not a["due_on_arrival"]]
        if timed:
            late = sorted(a["latency_s"] * 1e3 for a in timed)
            joined = f" ({len(shown) - len(timed)} already due when the page joined)" \
                if len(timed) < len(shown) else ""
            self.log(f"cue display: {len(shown)} cues shown{joined}, display latency median "
                     f"{late[len(late) // 2]:.0f} ms, worst {late[-1]:.0f} ms")
        else:
            self.log("cue display: no page acknowledged a cue on its schedule")

    def cue_acks(self) -> list[dict]:
        with self._lock:
            return [a for a in self.acks if a["kind"] == "cue"]

    def close(self) -> None:
        with self._lock:
            for q in self._clients:
                q.put(None)
        self._server.shutdown()
        self._server.server_close()
        self._thread.join(timeout=2.0)


def _handler(display: WebCueDisplay):
    class Handler(BaseHTTPRequestHandler):
        def log_message(self, *args) -> None:   # quiet: the terminal is the user's
            pass

        def handle(self) -> None:
            try:
                super().handle()
            except (BrokenPipeError, ConnectionResetError):   # a page closed mid-reply
                pass

        def do_GET(self) -> None:
            path = self.path.split("?", 1)[0]
            if path == "/time":
                return self._reply(json.dumps({"t": time.monotonic()}).encode(), "application/json")
            if path == "/events":
                return self._events()
            if path not in _FILES:
                return self.send_error(404)
            name, kind = _FILES[path]
            body = resources.files("brave_sim.session").joinpath("cue_page", name).read_bytes()
            self._reply(body, kind)

        def do_POST(self) -> None:
            if self.path != "/ack":
                return self.send_error(404)
            try:
                body = json.loads(self.rfile.read(int(self.headers.get("Content-Length", 0))))
                display._ack(body)
            except (ValueError, KeyError, TypeError):
                return self.send_error(400)
            self._reply(b"{}", "application/json")

        def _reply(self, body: bytes, kind: str) -> None:
            self.send_response(200)
            self.send_header("Content-Type", kind)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-store")
            self.end_headers()
            self.wfile.write(body)

        def _events(self) -> None:
            q: queue.Queue = queue.Queue()
            with display._lock:
                for message in display._state:
                    q.put(message)
                display._clients.append(q)
            self.send_response(200)
            self.send_header("Content-Type", "text/event-stream")
            self.send_header("Cache-Control", "no-store")
            self.end_headers()
            try:
                while True:
                    try:
                        message = q.get(timeout=1.0)
                    except queue.Empty:
                        self.wfile.write(b": keep-alive\n\n")   # finds a page that went away
                        self.wfile.flush()
                        continue
                    if message is None:
                        break
                    self.wfile.write(f"data: {json.dumps(message)}\n\n".encode())
                    self.wfile.flush()
            except (BrokenPipeError, ConnectionResetError):
                pass
            finally:
                with display._lock:
                    display._clients.remove(q)

    return Handler
