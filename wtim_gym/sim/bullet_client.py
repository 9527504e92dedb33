"""Creating a PyBullet client without its banners.

PyBullet prints from C (``import pybullet`` to stderr, ``connect`` to stdout), so Python-level
redirects do not silence it; the file descriptors are redirected around the calls instead.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator
from typing import Any

__all__ = ["BulletConnection", "connect", "disconnect", "quiet_fds"]


@contextlib.contextmanager
def quiet_fds() -> Iterator[None]:
    """Redirect the process's stdout and stderr file descriptors to /dev/null inside the block."""
    try:
        sys.stdout.flush()
        sys.stderr.flush()
        saved = [os.dup(1), os.dup(2)]
    except (OSError, ValueError):  # no real descriptors (some notebook front ends)
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, devnull):
            os.close(fd)


def connect(gui: bool = False) -> tuple[Any, int]:
    """Connect a DIRECT (or GUI) physics server quietly; returns ``(pybullet, client_id)``.

    Every call then passes ``physicsClientId=client_id`` (what ``BulletClient`` does, without its
    per-call wrapper, which costs 1–1.5 µs a call in the hot path).
    """
    if gui and sys.platform.startswith("linux") and not (os.environ.get("DISPLAY")
                                                         or os.environ.get("WAYLAND_DISPLAY")):
        # pybullet's GUI calls exit(1) from C when it cannot reach an X server
        raise RuntimeError("gui=True (render_mode='human') needs a display, but DISPLAY is not "
                           "set; use render_mode='rgb_array' for headless rendering")
    with quiet_fds():
        import pybullet

        cid = pybullet.connect(pybullet.GUI if gui else pybullet.DIRECT)
    if cid < 0:
        raise RuntimeError("could not connect a PyBullet physics server")
    return pybullet, cid


def disconnect(pybullet: Any, client_id: int) -> None:
    """Disconnect ``client_id`` quietly; a client already disconnected is left as it is."""
    if pybullet.isConnected(physicsClientId=client_id):
        with quiet_fds():
            pybullet.disconnect(physicsClientId=client_id)


class BulletConnection:
    """An open PyBullet client (DIRECT, or the GUI) that disconnects when closed or garbage
    collected: what an environment keeps for all its episodes, ``client`` being the
    ``(pybullet, client id)`` a :class:`~wtim_gym.sim.simulation.Simulation` builds in."""

    def __init__(self, gui: bool = False) -> None:
        self.client: tuple[Any, int] | None = connect(gui)

    def close(self) -> None:
        """Disconnect (again: nothing)."""
        if self.client is not None:
            client, self.client = self.client, None
            disconnect(*client)

    def __del__(self) -> None:  # pragma: no cover - best effort at interpreter exit
        try:
            self.close()
        except Exception:
            pass
