"""fabkit inside build123d (and CadQuery): a Miura-ori shell as a part, fused with a base plate.

``ThickOrigami`` is a build123d part object: inside ``with BuildPart():`` it is
aligned, rotated and combined like ``Box``. Here a 3 x 4 Miura-ori in 4 mm plies,
folded to 60 %, is sunk 1 mm into a plate and fused with it; the part is written
to STEP and read back (same solids, same volume). The plies alone go to a
labelled STEP assembly, the flat sheet's creases to a DXF for engraving, and, where
CadQuery is installed, the same plies through ``Workplane.thickOrigami`` to glTF.

Usage: python examples/modeller_miura_vault.py [OUT_DIR]
"""

import sys
from pathlib import Path

import numpy as np
from build123d import Align, Box, BuildPart, ExportDXF, Locations, Mode, Unit, export_step, import_step

from thick_panels.cad import ThickOrigami, crease_sketch

out = Path(sys.argv[1] if len(sys.argv) > 1 else "out")
out.mkdir(parents=True, exist_ok=True)

miura = ("miura", {"rows": 3, "cols": 4, "a": 40.0, "b": 30.0, "angle": 65.0})
shell = ThickOrigami(miura, thickness=4.0, percent=60.0, mode=Mode.PRIVATE)  # only to size the plate
size = shell.bounding_box().size
plate = (size.X + 40.0, size.Y + 40.0, 8.0)

with BuildPart() as vault:
    Box(*plate, align=(Align.CENTER, Align.CENTER, Align.MAX))
    with Locations((0, 0, -1.0)):  # sunk 1 mm into the plate, so that the two fuse
        roof = ThickOrigami(miura, thickness=4.0, percent=60.0, align=(Align.CENTER, Align.CENTER, Align.MIN))

plies = roof.panel_set.volumes()
print(f"{roof!r}: {plies.sum() / 1e3:.2f} cm^3 in {len(plies)} plies; plate {np.prod(plate) / 1e3:.1f} cm^3")
print(f"vault: {len(vault.part.solids())} solids, {vault.part.volume / 1e3:.2f} cm^3 after the union")
assert vault.part.volume < np.prod(plate) + plies.sum()  # the sunk millimetre is counted once

step = out / "miura_vault.step"
assert export_step(vault.part, str(step))
back = import_step(str(step))
assert len(back.solids()) == len(vault.part.solids())
assert abs(back.volume - vault.part.volume) <= 1e-6 * vault.part.volume
print(f"{step.name}: {len(back.solids())} solids, volume {back.volume / 1e3:.2f} cm^3, as written")

assembly = roof.compound()  # one labelled, coloured child per ply
assert export_step(assembly, str(out / "miura_plies.step"))
labels = [c.label for c in assembly.children]
print(f"miura_plies.step: {len(labels)} products, {labels[0]} ... {labels[-1]}")

sketch = crease_sketch(miura)
dxf = ExportDXF(unit=Unit.MM)
for kind in ("M", "V"):
    dxf.add_layer(f"crease-{kind}")
    dxf.add_shape(list(sketch.of(kind)), layer=f"crease-{kind}")
dxf.add_layer("outline")
dxf.add_shape(sketch.face.outer_wire(), layer="outline")
dxf.write(str(out / "miura_creases.dxf"))
counts = {kind: len(sketch.of(kind)) for kind in ("M", "V")}
print(f"miura_creases.dxf: sheet {sketch.face.area / 100:.1f} cm^2, {counts['M']} M and {counts['V']} V creases")

try:
    import cadquery as cq
except ImportError:
    print("cadquery not installed: skipping the Workplane plugin")
else:
    import thick_panels.cadquery  # noqa: F401  registers cq.Workplane.thickOrigami

    wp = cq.Workplane("XY").thickOrigami(miura, thickness=4.0, percent=60.0)
    np.testing.assert_allclose([s.Volume() for s in wp.vals()], [p.volume for p in roof.plies], rtol=1e-9)
    assembly_cq = thick_panels.cadquery.thick_origami_assembly(miura, thickness=4.0, percent=60.0)
    assembly_cq.export(str(out / "miura.glb"))  # cadquery's own glTF exporter
    print(f"cadquery: {len(wp.vals())} solids, the same volumes; miura.glb written")
