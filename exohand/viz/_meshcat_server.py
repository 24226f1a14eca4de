"""meshcat's server, bound to one address (``python -m exohand.viz._meshcat_server [HOST]``).

meshcat 0.3 binds its ZeroMQ socket to 127.0.0.1 but its web server to every interface
(tornado's default); this wrapper makes the web server listen on ``HOST`` too (default
127.0.0.1), so the viewer is not reachable from other machines unless asked for.
"""

from __future__ import annotations

import sys


def main() -> None:
    """Start the server on the host given as the first argument; prints its two URL lines."""
    host = sys.argv[1] if len(sys.argv) > 1 else "127.0.0.1"
    import tornado.web

    listen = tornado.web.Application.listen

    def bound(self, port, address="", **kwargs):
        return listen(self, port, address=host, **kwargs)

    tornado.web.Application.listen = bound
    from meshcat.servers import zmqserver

    bridge = zmqserver.ZMQWebSocketBridge(host=host)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    main()
