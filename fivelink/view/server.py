"""A meshcat server bound to one address (loopback by default), and its lifetime.

meshcat's own ``meshcat-server`` listens for browsers on every interface (tornado's default),
so anyone on the network sees the scene. This runs the same server (meshcat's
``ZMQWebSocketBridge``) in a subprocess with its web and ZeroMQ sockets bound to ``host``, and
ends it with the parent: on exit, Ctrl-C, SIGTERM and SIGHUP.

    python -m fivelink.view.server HOST     # prints zmq_url=... and web_url=...
"""

from __future__ import annotations

import atexit
import os
import re
import signal
import subprocess
import sys

LOOPBACK = "127.0.0.1"


def _serve(host: str) -> None:  # pragma: no cover - runs in the subprocess
    import tornado.web
    from meshcat.servers import zmqserver

    listen = tornado.web.Application.listen

    def bound_listen(self, port, address="", **kwargs):
        return listen(self, port, address=host, **kwargs)

    tornado.web.Application.listen = bound_listen  # type: ignore[method-assign]  # bind to host
    bridge = zmqserver.ZMQWebSocketBridge(host=host)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    signal.signal(signal.SIGHUP, lambda *_: sys.exit(0))
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass


def start(host: str = LOOPBACK) -> tuple[subprocess.Popen, str, str]:
    """Start the server on ``host``: (process, zmq_url, web_url). The process ends with this
    one (atexit, SIGTERM, SIGHUP)."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "fivelink.view.server", host],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    urls = {}
    assert proc.stdout is not None
    for line in proc.stdout:
        m = re.match(r"(zmq_url|web_url)=(.*)", line.strip())
        if m:
            urls[m.group(1)] = m.group(2)
        if len(urls) == 2:
            break
    if len(urls) != 2:
        proc.kill()
        from ..exceptions import FivelinkError

        raise FivelinkError(f"the meshcat server did not start on {host}")

    def stop(*_args) -> None:
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                proc.kill()

    atexit.register(stop)
    for sig in (signal.SIGTERM, signal.SIGHUP):
        previous = signal.getsignal(sig)

        def handler(signum, frame, previous=previous):
            stop()
            if callable(previous):
                previous(signum, frame)
            raise SystemExit(128 + signum)

        signal.signal(sig, handler)
    return proc, urls["zmq_url"], urls["web_url"]


if __name__ == "__main__":  # pragma: no cover
    _serve(sys.argv[1] if len(sys.argv) > 1 else os.environ.get("FIVELINK_VIEW_HOST", LOOPBACK))
