"""The direct STEP writer: read back by OpenCascade with the same solids, volumes, names and colours."""

from __future__ import annotations

import numpy as np
import pytest

from fabkit.errors import InputError
from fabkit.model import CreasePattern
from thick_panels import build_panels, export_step
from thick_panels import step as step_module
from thick_panels.motions import miura_motion
from thick_panels.offset import halfplane_offset, polygon_area
from thick_panels.plies import BOTTOM_COLOR, TOP_COLOR


@pytest.fixture(scope="module")
def miura():
    motion = miura_motion(3, 4, 20.0, 20.0, 60.0, percent=70.0, frames=4)
    return motion, build_panels(motion.crease_pattern, 3.0, fold_range=motion)


def _hex(color) -> str:
    r, g, b = (round(255 * c) for c in tuple(color)[:3])
    return f"#{r:02x}{g:02x}{b:02x}"


def test_reals_are_step_reals():
    values = np.array([[1.0, -0.0, 1e-07], [2.5e16, -3.25, 0.1], [1e-4, 9e15, 6.123233995736766e-17]])
    texts = step_module._triple_texts(values)
    assert texts[1].endswith(",-3.25,0.1)") and texts[2].startswith("(0.0001,9000000000000000.0,")
    for text, row in zip(texts, values):
        numbers = text.strip("()").split(",")
        assert all("." in x and "e" not in x for x in numbers)  # REAL: digits, a point, an E exponent
        assert [float(x) for x in numbers] == row.tolist()  # the same doubles read back


def test_parallel_file_equals_serial_and_reads_back(miura, tmp_path, monkeypatch):
    from build123d import import_step

    motion, ps = miura
    monkeypatch.setattr(step_module, "CHUNK_PLIES", 7)  # several chunks, formatted by two workers
    serial, parallel = tmp_path / "serial.step", tmp_path / "parallel.step"
    export_step(ps, motion.final, serial, workers=1)
    export_step(ps, motion.final, parallel, workers=2)
    assert serial.read_bytes() == parallel.read_bytes()
    assert not [p for p in tmp_path.iterdir() if p.name not in ("serial.step", "parallel.step")]
    shape = import_step(str(parallel))
    solids = shape.solids()
    assert len(solids) == len(ps.plies) == 2 * motion.crease_pattern.num_faces
    assert all(s.is_valid for s in solids)
    # volumes: each two-ply prism is its far-face half-plane offset times t, computed independently
    expected = sorted(polygon_area(halfplane_offset(p.polygon, p.speeds, 3.0)) * 3.0 for p in ps.plies)
    assert sorted(s.volume for s in solids) == pytest.approx(expected, rel=1e-9)
    by_label = {c.label: c for c in shape.children}
    assert sorted(by_label) == sorted(p.label for p in ps.plies)
    for ply in ps.plies[:4]:
        child = by_label[ply.label]
        assert _hex(child.color) == (TOP_COLOR if ply.side.value == "top" else BOTTOM_COLOR).lower()


def test_same_solids_as_opencascade(miura, tmp_path):
    from build123d import CenterOf, import_step

    motion, ps = miura
    export_step(ps, motion.final, tmp_path / "direct.step")
    export_step(ps, motion.final, tmp_path / "occt.step", writer="occt")
    direct = {c.label: c for c in import_step(str(tmp_path / "direct.step")).children}
    occt = {c.label: c for c in import_step(str(tmp_path / "occt.step")).children}
    assert sorted(direct) == sorted(occt)
    for label, child in direct.items():
        a, b = child.center(CenterOf.MASS), occt[label].center(CenterOf.MASS)
        assert np.allclose([a.X, a.Y, a.Z], [b.X, b.Y, b.Z], atol=1e-7)
        assert child.volume == pytest.approx(occt[label].volume, rel=1e-9)


def test_a_ply_of_several_pieces_goes_to_opencascade(tmp_path):
    # a trapezoid whose short top side vanishes inside the ply: two pieces fused by OpenCascade
    n = 4
    cp = CreasePattern([(0, 0), (40, 0), (22, 10), (18, 10)], [(i, (i + 1) % n) for i in range(n)],
                       ["B", "V", "B", "V"], None, [list(range(n))])
    ps = build_panels(cp, 4.0, style="tapered", fold_range=np.array([0, 2.2, 0, 2.2]))
    with pytest.raises(InputError, match="several pieces"):
        export_step(ps, None, tmp_path / "x.step", writer="direct")
    assert not (tmp_path / "x.step").exists()
    export_step(ps, None, tmp_path / "x.step")
    n_solids, volume, labels = step_module.read_step_solids(tmp_path / "x.step")
    assert n_solids == 1 and volume == pytest.approx(ps.plies[0].volume, rel=1e-9) and labels == ["P000-top"]


def test_batched_prisms_are_the_plies_pieces(miura):
    from thick_panels.brep import _vertical_prisms
    from thick_panels.plies import ply_transforms

    motion, ps = miura
    rot, trans = ply_transforms(ps, motion.final)
    batched = _vertical_prisms(ps, rot, trans, 0, len(ps.plies))
    assert len(batched) == len(ps.plies)  # every two-ply prism of the Miura-ori
    for i, (vertices, faces) in batched.items():
        (v, f), = ps.plies[i].pieces
        assert faces == f
        assert np.allclose(vertices, v @ rot[i].T + trans[i], rtol=0, atol=1e-12)
