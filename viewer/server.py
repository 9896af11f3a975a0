"""Starting and stopping a viser server quietly (the viewer prints its own lines).

Used by the running viewer (:mod:`viewer.app`) and the HTML export (:mod:`viewer.export`),
which records a scene on a private server.
"""

from __future__ import annotations

import contextlib
import io

import viser

__all__ = ["start_server", "stop_server"]


def start_server(host: str, port: int, label: str) -> viser.ViserServer:
    """A viser server, without the banner viser prints (the viewer prints its own URL line).

    Parameters
    ----------
    host : str
        Address to listen on.
    port : int
        Port to listen on; the next free one is taken when it is busy, 0 lets the system choose.
    label : str
        The server's label (shown by viser in the page).
    """
    with contextlib.redirect_stdout(io.StringIO()):
        return viser.ViserServer(host=host, port=port, label=label, verbose=False)


def stop_server(server: viser.ViserServer) -> None:
    """Stop a server without viser's "Server stopped" line."""
    with contextlib.redirect_stdout(io.StringIO()):
        server.stop()
