"""The live viewer: a viser server (it serves its own web client) showing a :class:`ViewMotion`.

:class:`Viewer` builds the scene (the folded sheet with its creases, the flat
crease pattern beside it), the controls (fold-percent slider, play, thick
panels, collision highlights, strain colours, exports) and pushes a new
state to every client on :meth:`Viewer.set_percent`. Thick panels and the
collision check are computed the first time they are switched on.
"""

from __future__ import annotations

import contextlib
import io
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np
from numpy.typing import NDArray

from fabkit.errors import FabkitError, InputError
from fabkit.model import FoldedState
from fabkit.view import require_viser
from fabkit.view.scene import (
    COLLISION_RGB,
    SHEET_RGB,
    STRAIN_BINS,
    PanelMeshes,
    ViewMotion,
    panel_meshes,
    sheet_layout,
    sheet_mesh,
    state_at,
    strain_at,
    strain_bins,
    strain_rgb,
)

PATTERN_RGB = (250, 246, 236)
"""The flat crease pattern's paper."""
TOP_RGB = (227, 184, 119)  # thick_panels.plies.TOP_COLOR
BOTTOM_RGB = (111, 147, 192)  # thick_panels.plies.BOTTOM_COLOR
LINE_PIXELS = 2.0
"""Crease line width on screen, pixels."""
TRIM_PERCENT = 90.0
"""Default trim percent of the thick panels: a fold to 100% (flat) leaves no thickness."""
MESH_STYLE = {"flat_shading": True, "cast_shadow": False, "receive_shadow": False}
"""Facets drawn flat; no shadows (they cost much in a browser without a GPU and say little here)."""
PLAY_SECONDS = 4.0
"""Time the play button takes from flat to the motion's end."""


@dataclass
class Exported:
    """The last file an export button made: name and bytes."""

    name: str
    content: bytes


class Viewer:
    """A viser scene of a motion with a fold slider.

    Args:
        vm: the motion.
        title: shown at the top of the controls (the input's name).
        host, port: where the server listens (port 0: the OS picks a free one).
        thickness: ply thickness of the thick panels, mm.
        trim: the percent the panels are trimmed for (volume trim: they fold free up to it
            and collide beyond); default the motion's end, at most :data:`TRIM_PERCENT`.
        panels: show the thick panels from the start.
        gui: add the controls (False for the static page's recording).
        verbose: viser's own start-up lines.
    """

    def __init__(
        self,
        vm: ViewMotion,
        *,
        title: str = "",
        host: str = "127.0.0.1",
        port: int = 8080,
        thickness: float = 3.0,
        trim: float | None = None,
        panels: bool = False,
        gui: bool = True,
        verbose: bool = False,
    ) -> None:
        viser = require_viser()
        self.vm = vm
        self.title = title
        self.thickness = float(thickness)
        wanted = TRIM_PERCENT if trim is None else max(float(trim), 0.0)
        self.trim = float(min(wanted, vm.max_percent))
        self.layout = sheet_layout(vm)
        self.mesh = sheet_mesh(vm.crease_pattern)
        self.percent = 0.0
        self.pushes = 0
        self.last_export: Exported | None = None
        self._lock = threading.RLock()
        self._panels: PanelMeshes | None = None
        self._panel_error: str | None = None
        self._collisions: Any = None
        self._panel_nodes: list[tuple[Any, NDArray[np.int64]]] = []
        self._panel_red: tuple[int, ...] = ()
        self._strain_nodes: list[Any] = []
        self._playing = False
        with quiet(not verbose):  # viser prints a banner and "Server stopped" on stdout
            self.server = viser.ViserServer(host=host, port=port, verbose=verbose)
        self.port = int(self.server.get_port())
        self._build_scene()
        self.show_panels = False
        self.show_collisions = False
        self.show_strain = vm.strain is not None
        self.gui: dict[str, Any] = {}
        self.caption = None
        if gui:
            self._build_gui()
        else:  # the static page has no controls: a caption says the percent
            lo = self.layout.place_pattern(vm.crease_pattern).min(axis=0) - np.array([0.0, 0.2, 0.0])
            self.caption = self.server.scene.add_label("/caption", self._caption(), position=tuple(lo),
                                                       anchor="top-left")
        if panels:
            self.set_panels(True)
        self.set_percent(0.0)

    # ------------------------------------------------------------ scene
    def _build_scene(self) -> None:
        scene = self.server.scene
        scene.set_up_direction("+z")
        scene.configure_default_lights(cast_shadow=False)
        scene.configure_environment_map(None)  # its maps take a browser without a GPU a minute
        scene.add_light_hemisphere("/light/sky", sky_color=(255, 255, 255), ground_color=(150, 150, 165),
                                   intensity=0.7, position=(0.0, 0.0, 1.0))  # sheets' undersides not black
        self.server.gui.configure_theme(show_share_button=False)  # sharing needs the network
        cp = self.vm.crease_pattern
        flat = self.layout.place_pattern(cp)
        tris = self.mesh.triangles.astype(np.uint32)
        scene.add_mesh_simple("/pattern/sheet", flat, tris, color=PATTERN_RGB, side="double", **MESH_STYLE)
        colours = np.repeat(self.mesh.segment_rgb[:, None], 2, axis=1)
        lift = np.array([0.0, 0.0, 1e-3], dtype=np.float32)
        if len(self.mesh.segments):
            scene.add_line_segments("/pattern/creases", flat[self.mesh.segments] + lift, colours,
                                    thickness=LINE_PIXELS, thickness_units="screen")
        start = self.layout.place(self.vm.coords[0])
        self.sheet = scene.add_mesh_simple("/folded/sheet", start, tris, color=SHEET_RGB, side="double",
                                           **MESH_STYLE)
        self.creases = None
        if len(self.mesh.segments):
            self.creases = scene.add_line_segments("/folded/creases", start[self.mesh.segments], colours,
                                                   thickness=LINE_PIXELS, thickness_units="screen")
        everything = np.vstack([flat, self.layout.place(self.vm.coords.reshape(-1, 3))])
        lo, hi = everything.min(axis=0), everything.max(axis=0)
        centre, radius = 0.5 * (lo + hi), 0.5 * float(np.linalg.norm(hi - lo))
        target = centre + np.array([0.3 * radius, 0.0, 0.0])  # the scene left of the controls
        self.server.initial_camera.look_at = tuple(target)
        self.server.initial_camera.position = tuple(target + radius * np.array([0.25, -1.5, 1.1]))

    # -------------------------------------------------------------- gui
    def _build_gui(self) -> None:
        gui = self.server.gui
        vm = self.vm
        cp = vm.crease_pattern
        gui.add_markdown(
            f"**{self.title or 'fabkit view'}**: {cp.num_vertices} vertices, {cp.num_faces} faces, "
            f"{len(vm.percents)} frames to {vm.max_percent:.4g}% ({vm.model})"
        )
        slider = gui.add_slider("fold %", min=0.0, max=max(vm.max_percent, 1e-6), step=0.1, initial_value=0.0)
        play = gui.add_button("play")
        readout = gui.add_markdown(self._readout(state_at(vm, 0.0)))
        panels = gui.add_checkbox("thick panels", initial_value=False)
        thickness = gui.add_number("thickness (mm)", initial_value=self.thickness, min=1e-3, step=0.5)
        trim = gui.add_number("trim for (%)", initial_value=round(self.trim, 2), min=0.1,
                              max=max(vm.max_percent, 0.1), step=1.0,
                              hint="panels are volume-trimmed to fold free up to this percent")
        collisions = gui.add_checkbox("collisions", initial_value=False)
        strain = gui.add_checkbox("strain colours", initial_value=self.show_strain,
                                  disabled=vm.strain is None,
                                  hint="per-face strain of a compliant fold" if vm.strain is not None
                                  else "this motion carries no strain")
        message = gui.add_markdown("")
        with gui.add_folder("export current state"):
            buttons = {kind: gui.add_button(kind) for kind in ("FOLD", "OBJ", "STEP")}
        self.gui = dict(slider=slider, play=play, readout=readout, panels=panels, thickness=thickness,
                        trim=trim, collisions=collisions, strain=strain, message=message, **buttons)

        @slider.on_update
        def _(_: Any) -> None:
            if not self._playing:
                self.set_percent(float(slider.value))

        @play.on_click
        def _(_: Any) -> None:
            threading.Thread(target=self.play, daemon=True).start()

        @panels.on_update
        def _(_: Any) -> None:
            self.set_panels(bool(panels.value))

        @thickness.on_update
        def _(_: Any) -> None:
            self.set_thickness(float(thickness.value))

        @trim.on_update
        def _(_: Any) -> None:
            self.set_thickness(self.thickness, trim=float(trim.value))

        @collisions.on_update
        def _(_: Any) -> None:
            self.set_collisions(bool(collisions.value))

        @strain.on_update
        def _(_: Any) -> None:
            self.show_strain = bool(strain.value) and self.vm.strain is not None
            self.set_percent(self.percent)

        for kind, button in buttons.items():
            button.on_click(self._export_handler(kind))

    def _say(self, text: str) -> None:
        if "message" in self.gui:
            self.gui["message"].content = text

    def _readout(self, state: FoldedState) -> str:
        z = state.vertices_coords[:, 2]
        fold = float(np.degrees(np.abs(state.edges_foldAngle)).max(initial=0.0))
        unit = self.vm.crease_pattern.frame_unit
        height = float(np.ptp(z))
        text = f"state: {state.percent:.1f}%, height {height:.2f} {unit}, largest fold {fold:.1f} deg"
        strain = strain_at(self.vm, self.percent) if self.show_strain else None
        if strain is not None:
            top = float(self.vm.strain.max())
            text += f"; strain up to {float(strain.max(initial=0.0)):.3g} (red: {top:.3g})"
        return text

    def _caption(self) -> str:
        return f"{self.title or 'fabkit view'}: {self.percent:.0f}% ({self.vm.model})"

    # ------------------------------------------------------------ state
    def state(self) -> FoldedState:
        """The state shown now."""
        return state_at(self.vm, self.percent)

    def set_percent(self, percent: float) -> None:
        """Show the state at ``percent`` (clamped to the motion) on every client."""
        with self._lock:
            self.percent = float(np.clip(percent, 0.0, self.vm.max_percent))
            state = self.state()
            placed = self.layout.place(state.vertices_coords)
            red = self._red_plies()
            if red != self._panel_red and self.show_panels:
                self._panel_red = red
                self._make_panel_nodes()
            with self.server.atomic():
                self._push_sheet(placed)
                if self.show_panels and self._panels is not None:
                    moved = self.layout.place(self._panels.placed(state))
                    for node, ids in self._panel_nodes:
                        node.vertices = moved[ids]
                if "readout" in self.gui:
                    self.gui["readout"].content = self._readout(state)
                if self.caption is not None:
                    self.caption.text = self._caption()
            self.server.flush()  # send now, not at the end of viser's 1/60 s window
            self.pushes += 1

    def _push_sheet(self, placed: NDArray[np.float32]) -> None:
        """The folded sheet (hidden under thick panels), plain or in strain colours, and its creases."""
        if self.creases is not None:
            self.creases.points = placed[self.mesh.segments]
        strain = strain_at(self.vm, self.percent) if self.show_strain and not self.show_panels else None
        self._clear_strain()
        plain = strain is None and not self.show_panels
        if self.sheet.visible != plain:
            self.sheet.visible = plain
        if plain:
            self.sheet.vertices = placed
        if strain is None:
            return
        steps = strain_bins(strain, float(self.vm.strain.max()))[self.mesh.triangle_faces]
        for k in range(STRAIN_BINS):
            tri = self.mesh.triangles[steps == k]
            if len(tri):
                ids, inverse = np.unique(tri, return_inverse=True)
                self._strain_nodes.append(self.server.scene.add_mesh_simple(
                    f"/folded/strain/{k}", placed[ids], inverse.reshape(-1, 3).astype(np.uint32),
                    color=strain_rgb(k), side="double", **MESH_STYLE))

    def _clear_strain(self) -> None:
        for node in self._strain_nodes:
            node.remove()
        self._strain_nodes = []

    def play(self, seconds: float = PLAY_SECONDS) -> None:
        """Run the slider from 0 to the motion's end in about ``seconds``."""
        if self._playing:
            return
        self._playing = True
        try:
            start = time.perf_counter()
            while True:
                t = min((time.perf_counter() - start) / seconds, 1.0)
                self.set_percent(t * self.vm.max_percent)
                if "slider" in self.gui:
                    self.gui["slider"].value = round(self.percent, 1)
                if t >= 1.0:
                    break
                time.sleep(1 / 30)
        finally:
            self._playing = False

    # ------------------------------------------------------------ panels
    def panel_meshes(self) -> PanelMeshes:
        """The thick panels of the motion (built on first use, trimmed for the whole motion)."""
        if self._panels is None:
            from thick_panels import build_panels
            from thick_panels.command import panel_fit
            from thick_panels.panels import PANEL_TOLERANCE_MM

            if self._panel_error is not None:
                raise InputError(self._panel_error)
            try:
                panel_fit(self.vm.motion(), PANEL_TOLERANCE_MM)  # a panel that bends (a soft fold) is refused
                trimmed = self.vm.motion(self.trim)
                panel_set = build_panels(self.vm.crease_pattern, self.thickness, fold_range=trimmed)
                meshes = panel_meshes(panel_set)
            except FabkitError as err:
                self._panel_error = f"thick panels: {err}"
                raise InputError(self._panel_error) from None
            self._panels = meshes
        return self._panels

    def set_panels(self, on: bool) -> None:
        """Show or hide the thick panels."""
        with self._lock:
            if on:
                try:
                    self.panel_meshes()
                except InputError as err:
                    self._say(str(err))
                    if "panels" in self.gui:
                        self.gui["panels"].value = False
                    on = False
            self.show_panels = on
            self._make_panel_nodes()
            self.set_percent(self.percent)

    def set_thickness(self, thickness: float, trim: float | None = None) -> None:
        """Rebuild the thick panels for another ply thickness (mm) or trim percent."""
        if not (np.isfinite(thickness) and thickness > 0):
            self._say(f"thickness must be a positive number of mm, got {thickness:g}")
            return
        if trim is not None and not (np.isfinite(trim) and 0 < trim):
            self._say(f"trim must be a positive percent, got {trim:g}")
            return
        with self._lock:
            self.thickness = float(thickness)
            if trim is not None:
                self.trim = float(min(trim, self.vm.max_percent))
            self._panels, self._panel_error, self._collisions = None, None, None
            if self.show_collisions:
                self.set_collisions(True)
            elif self.show_panels:
                self.set_panels(True)

    def _make_panel_nodes(self) -> None:
        for node, _ in self._panel_nodes:
            node.remove()
        self._panel_nodes = []
        if not self.show_panels or self._panels is None:
            return
        moved = self.layout.place(self._panels.placed(self.state()))
        colours = {"top": TOP_RGB, "bottom": BOTTOM_RGB, "collision": COLLISION_RGB}
        for name, ids, tris in self._panels.groups(self._panel_red):
            node = self.server.scene.add_mesh_simple(f"/panels/{name}", moved[ids], tris.astype(np.uint32),
                                                     color=colours[name], **MESH_STYLE)
            self._panel_nodes.append((node, ids))

    # -------------------------------------------------------- collisions
    def collisions(self) -> Any:
        """The collision report of the thick panels over the motion (computed on first use)."""
        if self._collisions is None:
            from thick_panels import check_collisions

            self._collisions = check_collisions(self.panel_meshes().panel_set, self.vm.motion(), samples=50)
        return self._collisions

    def set_collisions(self, on: bool) -> None:
        """Highlight the colliding ply pairs (red) from the first colliding percent on."""
        with self._lock:
            self.show_collisions = on
            if on:
                try:
                    report = self.collisions()
                except FabkitError as err:
                    self._say(str(err))
                    self.show_collisions = False
                    if "collisions" in self.gui:
                        self.gui["collisions"].value = False
                    return
                if report.ok:
                    self._say(f"no collision over the motion ({len(report.percents)} states checked)")
                else:
                    pairs = ", ".join(" x ".join(p.labels) for p in report.pairs[:6])
                    more = f" (+{len(report.pairs) - 6})" if len(report.pairs) > 6 else ""
                    self._say(f"first collision at {report.first_percent:.4g}%: {pairs}{more}")
                if not self.show_panels:
                    if "panels" in self.gui:
                        self.gui["panels"].value = True
                    self.set_panels(True)
            self.set_percent(self.percent)

    def _red_plies(self) -> tuple[int, ...]:
        report = self._collisions
        if not self.show_collisions or report is None or report.ok:
            return ()
        if self.percent < report.first_percent - 1e-9:
            return ()
        return tuple(sorted({q for pair in report.pairs for q in pair.plies}))

    # ------------------------------------------------------------ export
    def export(self, kind: str) -> Exported:
        """The state shown as a file: ``FOLD`` (folded state), ``OBJ`` (sheet) or ``STEP`` (plies)."""
        from fabkit.view.export import state_file

        panel_set = self.panel_meshes().panel_set if kind == "STEP" else None
        name, content = state_file(kind, self.state(), panel_set, stem=Path(self.title or "fabkit").stem)
        self.last_export = Exported(name, content)
        return self.last_export

    def _export_handler(self, kind: str) -> Callable[[Any], None]:
        def handler(event: Any) -> None:
            try:
                out = self.export(kind)
            except (FabkitError, OSError) as err:
                self._say(f"export {kind}: {err}")
                return
            self._say(f"exported {out.name} ({len(out.content):,} bytes)")
            if event.client is not None:
                event.client.send_file_download(out.name, out.content, save_immediately=True)

        return handler

    # ---------------------------------------------------------- lifetime
    def stop(self) -> None:
        self._playing = False
        with quiet():
            self.server.stop()


@contextlib.contextmanager
def quiet(on: bool = True) -> Iterator[None]:
    """Hold what is printed on stdout inside the block (viser's status lines)."""
    if not on:
        yield
        return
    with contextlib.redirect_stdout(io.StringIO()):
        yield


def free_port(host: str = "127.0.0.1") -> int:
    """A TCP port nobody listens on now."""
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])
