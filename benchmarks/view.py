"""Benchmark: states per second that ``fabkit view`` pushes to a client, 1,000 panels with thick panels on.

A Miura-ori of ``rows x cols`` panels (default 25 x 40 = 1,000) is folded to 90% by the rigid
solver; the viewer shows it with the thick panels on (2,000 plies). A websocket client (the
``websockets`` package viser uses; no browser, whose software rendering would be timed instead)
connects as the page would. Each state is pushed with :meth:`Viewer.set_percent`, and the next is
pushed only once the client has received the previous one's message whole, so every state
counted was delivered (viser would otherwise merge updates the client has not yet taken).

Prints the states per second (wall) beside the aim (20), the ratio, the process CPU time per
state (server and client threads together, one process), the bytes per state, and the one-off
costs (folding, building the panels). Best of 3 sweeps of 60 states.

    python benchmarks/view.py [--rows 25 --cols 40] [--states 60]
"""

from __future__ import annotations

import argparse
import threading
import time

import numpy as np

AIM_STATES_PER_S = 20.0


class Client:
    """A websocket client of the viewer counting the messages it receives."""

    def __init__(self, port: int) -> None:
        import viser
        from websockets.sync.client import connect

        protocol = f"viser-v{viser.__version__}"
        self.ws = connect(f"ws://127.0.0.1:{port}", subprotocols=[protocol], max_size=None)
        self.count = 0
        self.bytes = 0
        self.cond = threading.Condition()
        threading.Thread(target=self._receive, daemon=True).start()

    def _receive(self) -> None:
        try:
            for message in self.ws:
                with self.cond:
                    self.count += 1
                    self.bytes += len(message)
                    self.cond.notify_all()
        except Exception:  # noqa: BLE001 - the server stopped
            pass

    def wait_beyond(self, count: int, timeout: float = 30.0) -> None:
        with self.cond:
            if not self.cond.wait_for(lambda: self.count > count, timeout=timeout):
                raise TimeoutError(f"no message from the viewer in {timeout} s")

    def settle(self, quiet: float = 0.5) -> None:
        """Wait until no message has come for ``quiet`` seconds."""
        last = -1
        while last != self.count:
            last = self.count
            time.sleep(quiet)

    def close(self) -> None:
        self.ws.close()


def sweep(viewer, client: Client, states: int) -> tuple[float, float, float]:  # noqa: ANN001
    """Push ``states`` states, each once the last arrived: (wall s, CPU s, bytes)."""
    percents = np.linspace(0.0, viewer.vm.max_percent, states + 1)[1:]
    if viewer.percent != 0.0:
        seen = client.count
        viewer.set_percent(0.0)
        client.wait_beyond(seen)
    client.settle(0.2)
    b0 = client.bytes
    t0, c0 = time.perf_counter(), time.process_time()
    for p in percents:
        seen = client.count
        viewer.set_percent(float(p))
        client.wait_beyond(seen)
    return time.perf_counter() - t0, time.process_time() - c0, float(client.bytes - b0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rows", type=int, default=25)
    parser.add_argument("--cols", type=int, default=40)
    parser.add_argument("--states", type=int, default=60)
    parser.add_argument("--thickness", type=float, default=2.0)
    args = parser.parse_args()

    from fabkit.patterns import miura
    from fabkit.rigid import fold
    from fabkit.view.scene import view_motion
    from fabkit.view.server import Viewer, free_port

    cp = miura(rows=args.rows, cols=args.cols)
    t0 = time.perf_counter()
    vm = view_motion(fold(cp, percent=90.0, frames=20), model="rigid")
    t_fold = time.perf_counter() - t0
    viewer = Viewer(vm, port=free_port(), thickness=args.thickness, gui=False)
    t0 = time.perf_counter()
    viewer.set_panels(True)
    t_panels = time.perf_counter() - t0
    meshes = viewer.panel_meshes()
    client = Client(viewer.port)
    try:
        client.wait_beyond(0)
        runs = [sweep(viewer, client, args.states) for _ in range(3)]
    finally:
        client.close()
        viewer.stop()
    wall, cpu, size = min(runs)
    rate = args.states / wall
    print(f"fabkit view: Miura-ori {args.rows} x {args.cols} = {cp.num_faces} panels, "
          f"{len(meshes.panel_set.plies)} plies ({len(meshes.vertices):,} ply vertices, "
          f"{len(meshes.triangles):,} triangles), thickness {args.thickness:g} mm")
    print(f"  one-off: fold to 90% in 20 frames {t_fold:.2f} s; "
          f"thick panels (build + meshes) {t_panels:.2f} s")
    print(f"  states pushed and received: {rate:.1f} /s (wall, best of 3 x {args.states}); aim >= "
          f"{AIM_STATES_PER_S:g} /s; ratio {rate / AIM_STATES_PER_S:.2f}")
    print(f"  per state: {1000 * wall / args.states:.1f} ms wall, "
          f"{1000 * cpu / args.states:.1f} ms process CPU, "
          f"{size / args.states / 1e6:.2f} MB sent")
    print("  all sweeps (wall s, CPU s): " + ", ".join(f"({w:.2f}, {c:.2f})" for w, c, _ in runs))


if __name__ == "__main__":
    main()
