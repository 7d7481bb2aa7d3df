"""The ``fabkit`` command line: parse, call the library, report.

Every command turns bad input into one line on stderr and exit status 2; no
traceback, and no output file left half-written (the writers rename a
temporary file into place only when it is complete).
"""

from __future__ import annotations

import inspect
import json
import sys
from pathlib import Path
from typing import Any, Callable, Optional

import typer

from fabkit import _startup
from fabkit.errors import FabkitError, InputError

_startup.install()  # scipy's numpy clone without numpy's unused submodules; typer values without pydantic

app = typer.Typer(
    name="fabkit",
    help="Computational origami for fabrication: crease patterns, folding, thick panels, STEP, DXF.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)


class _PatternGroup(typer.core.TyperGroup):
    """The ``pattern`` group: its generator commands are built on first look at them (the
    generators import numpy, which ``fabkit --help`` and other commands' startup need not)."""

    @property
    def commands(self) -> Any:
        if self._pending:
            self._pending = False
            self._commands.update(_pattern_commands())
        return self._commands

    @commands.setter
    def commands(self, value: Any) -> None:
        self._commands, self._pending = value, True


pattern_app = typer.Typer(
    cls=_PatternGroup,
    help="Generate a parametric crease pattern (mm).\n\nExample: fabkit pattern miura --rows 6 --cols 8 -o miura.fold",
    no_args_is_help=True,
)
app.add_typer(pattern_app, name="pattern")

OUTPUT_HELP = "Output file: .fold, .svg, .cp (ORIPA), .obj or .stl by suffix."
INPUT_HELP = "Crease pattern or folded state: .fold, .svg (Origami Simulator colours), .cp or .opx (ORIPA)"
TOL_HELP = (
    "Drawing tolerance for .svg/.cp/.opx, in the drawing's units (mm for SVG): ends closer than this are one "
    "point, an end this close to a line splits it. Default: 1e-3 of the drawing's diagonal, at most 1/8 of "
    "its shortest stroke. FOLD files keep their own topology."
)


def _tol_option() -> Any:
    return typer.Option(None, "--tol", help=TOL_HELP)


def _checked_tol(tol: Optional[float]) -> Optional[float]:
    """The ``--tol`` value, refused unless a positive finite number."""
    import math

    if tol is not None and not (math.isfinite(tol) and tol > 0):
        raise InputError(f"must be a positive number, got {tol:g}", where="--tol")
    return tol


def _finite(value: Optional[float], option: str, *, positive: bool = False, minimum: Optional[float] = None) -> None:
    """Refuse a non-finite option value (nan, inf, 1e400), one that is not positive, or one below ``minimum``."""
    import math

    if value is None:
        return
    if not math.isfinite(value):
        raise InputError(f"must be a finite number, got {value:g}", where=option)
    if positive and not value > 0:
        raise InputError(f"must be a positive number, got {value:g}", where=option)
    if minimum is not None and value < minimum:
        raise InputError(f"must be at least {minimum:g}, got {value:g}", where=option)


def _checked_frames(frames: int, vertices: int | None = None) -> None:
    """``--frames`` at least 1, within :data:`fabkit.limits.FRAMES`, and frames x vertices within
    :data:`fabkit.limits.FRAME_COORDINATES` (checked before folding)."""
    from fabkit import limits

    if frames < 1:
        raise InputError(f"--frames must be at least 1, got {frames}")
    limits.FRAMES.check(frames, what="--frames")
    if vertices is not None:
        limits.FRAME_COORDINATES.check(frames * vertices, what=f"--frames {frames} x {vertices} vertices")


def _checked_model(model: str) -> None:
    if model not in ("rigid", "compliant", "auto"):
        raise InputError(f"must be rigid, compliant or auto, got {model!r}", where="--model")


def _echo_err(message: str) -> None:
    typer.echo(f"fabkit: error: {message}", err=True)


def _stdout_is_terminal() -> bool:
    return sys.stdout.isatty()


# ----------------------------------------------------------------- pattern
def _pattern_command(name: str, generator: Callable[..., Any]) -> Callable[..., None]:
    """A typer command for a generator: its keyword parameters become options."""
    signature = inspect.signature(generator)
    params = []
    for p in signature.parameters.values():
        if p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
            continue
        annotation = type(p.default) if p.default is not inspect.Parameter.empty else float
        if annotation not in (int, float, bool, str):
            annotation = float
        option = typer.Option(p.default, f"--{p.name.replace('_', '-')}", help=_param_help(generator, p.name))
        params.append(inspect.Parameter(p.name, inspect.Parameter.KEYWORD_ONLY, default=option, annotation=annotation))
    output = inspect.Parameter(
        "output",
        inspect.Parameter.KEYWORD_ONLY,
        default=typer.Option(..., "-o", "--output", help=OUTPUT_HELP),
        annotation=Path,
    )

    def command(**kwargs: Any) -> None:
        out = kwargs.pop("output")
        from fabkit import limits
        from fabkit.io import write

        for key, value in kwargs.items():
            if isinstance(value, float):
                _finite(value, f"--{key.replace('_', '-')}")
        rows, cols = kwargs.get("rows"), kwargs.get("cols")
        if isinstance(rows, int) and isinstance(cols, int) and rows > 0 and cols > 0:
            limits.VERTICES.check((rows + 1) * (cols + 1), what=f"--rows {rows} x --cols {cols}: grid points")

        cp = generator(**kwargs)
        write(out, cp)
        typer.echo(
            f"{name}: {cp.num_vertices} vertices, {cp.num_edges} edges, {cp.num_faces} faces -> {out}"
        )

    command.__signature__ = inspect.Signature(params + [output])  # type: ignore[attr-defined]
    command.__name__ = name.replace("-", "_")
    doc = inspect.getdoc(generator) or name
    command.__doc__ = doc.split("\n\n")[0] + f"\n\n\b\nExample:\n  fabkit pattern {name} -o {name}.fold"
    return command


def _param_help(generator: Callable[..., Any], name: str) -> str:
    """The ``name: text`` line of a Google-style Args section, if present."""
    doc = inspect.getdoc(generator) or ""
    lines = doc.splitlines()
    for i, line in enumerate(lines):
        stripped = line.strip()
        if stripped.startswith(f"{name}:") or stripped.startswith(f"{name} ("):
            text = stripped.split(":", 1)[1].strip()
            indent = len(line) - len(line.lstrip())
            for more in lines[i + 1 :]:
                if more.strip() and len(more) - len(more.lstrip()) > indent:
                    text += " " + more.strip()
                else:
                    break
            return text
    return ""


def _pattern_commands() -> dict[str, Any]:
    """The click commands of the pattern generators, by name (built as ``pattern_app`` would)."""
    try:
        from fabkit.patterns import GENERATORS
    except ImportError:  # pragma: no cover - the package ships with fabkit
        return {}
    generators = typer.Typer(no_args_is_help=True, rich_markup_mode=None)
    for name, generator in GENERATORS.items():
        generators.command(name)(_pattern_command(name, generator))
    if len(GENERATORS) == 1:  # pragma: no cover - typer builds a lone command without a group
        generators.callback()(lambda: None)
    return dict(typer.main.get_group(generators).commands)


# ----------------------------------------------------------------- convert
@app.command()
def convert(
    source: Path = typer.Argument(..., metavar="IN", help=INPUT_HELP),
    target: Path = typer.Argument(..., metavar="OUT", help=OUTPUT_HELP),
    tol: Optional[float] = _tol_option(),
) -> None:
    """Convert between formats.

    A folded FOLD converts to .obj/.stl as its folded key frame; to .svg as its
    crease pattern.

    \b
    Examples:
      fabkit convert cp.svg cp.fold
      fabkit convert folded.fold folded.obj
      fabkit convert drawing.cp cp.fold --tol 0.05
    """
    from fabkit.io import read, write

    obj = read(source, tolerance=_checked_tol(tol))
    write(target, obj)
    typer.echo(f"{source} -> {target}")


# ------------------------------------------------------------------- check
@app.command()
def check(
    source: Path = typer.Argument(..., metavar="IN", help=INPUT_HELP),
    as_json: bool = typer.Option(False, "--json", help="Print the report as JSON."),
    angle_tolerance: float = typer.Option(0.01, "--angle-tol", help="Angle tolerance, degrees."),
    relative_tolerance: float = typer.Option(1e-6, "--rel-tol", help="Planarity / isometry tolerance, relative."),
    rigid_dof: Optional[bool] = typer.Option(
        None, "--dof/--no-dof", help="Rigid DOF of a folded state (rank of C) [default: up to 50,000 columns]."
    ),
    tol: Optional[float] = _tol_option(),
) -> None:
    """Check Kawasaki, Maekawa, developability, (folded) planarity and isometry, DOF.

    Exit status: 0 every check holds, 1 violations found, 2 bad input.

    \b
    Examples:
      fabkit check cp.fold
      fabkit check folded.fold --json > report.json
    """
    import numpy as np

    from fabkit.checks import check_all
    from fabkit.io import read
    from fabkit.model import CreasePattern, Motion

    for name, value in (("--angle-tol", angle_tolerance), ("--rel-tol", relative_tolerance)):
        if not (np.isfinite(value) and value > 0):
            raise InputError(f"must be a positive number, got {value:g}", where=name)
    obj = read(source, tolerance=_checked_tol(tol))
    target = obj.final if isinstance(obj, Motion) else obj
    report = check_all(
        target, angle_tolerance=float(np.radians(angle_tolerance)), relative_tolerance=relative_tolerance
    )
    report["file"] = str(source)
    cp = target if isinstance(target, CreasePattern) else target.crease_pattern
    report["import"] = _import_report(cp)
    if isinstance(obj, Motion) and rigid_dof is not False:
        report["rigid_dof"] = _rigid_dof(target, force=bool(rigid_dof))
    if as_json:
        typer.echo(json.dumps(report, indent=2))
    else:
        _print_check_table(report)
    raise typer.Exit(0 if report["ok"] else 1)


def _import_report(cp: Any) -> dict[str, Any]:
    """What reading the drawing did: the snapping (``fabkit:import``) and the curves (``fabkit:curves``)."""
    out: dict[str, Any] = {}
    for key, name in (("fabkit:import", "snapping"), ("fabkit:curves", "curves")):
        value = cp.metadata.get(key)
        if isinstance(value, dict):
            out[name] = dict(value)
    return out


def _rigid_dof(state: Any, force: bool = False) -> dict[str, Any]:
    """Infinitesimal DOF of a folded state: columns of C less its numerical rank.

    Without ``force`` only where it is cheap: E_in or 3 V_in at most
    ``fabkit.rigid.analysis.CHECK_LIMIT``, and (beyond the dense SVD) at most
    ``CHECK_NULLITY`` degrees of freedom, which keeps a refusal under a second.
    """
    from fabkit.errors import FabkitError as _Error
    from fabkit.rigid import dof
    from fabkit.rigid.analysis import CHECK_LIMIT, CHECK_NULLITY, NULLITY_LIMIT

    cp = state.crease_pattern
    size = min(len(cp.interior_edges), 3 * len(cp.interior_vertices))
    if size > CHECK_LIMIT and not force:
        return {"dof": None, "reason": f"skipped: C is {size} wide (over {CHECK_LIMIT}); use --dof to compute it"}
    try:
        return {"dof": dof(cp, state, limit=NULLITY_LIMIT if force else CHECK_NULLITY), "tolerance": 1e-8}
    except _Error as err:
        more = "" if force else f"; use --dof to count up to {NULLITY_LIMIT}"
        return {"dof": None, "reason": f"{err}{more}"}


def _print_check_table(report: dict[str, Any]) -> None:
    from rich.console import Console
    from rich.table import Table

    console = Console(highlight=False)
    assign = ", ".join(f"{k} {v}" for k, v in report["assignments"].items())
    console.print(
        f"{report['file']}: {report['vertices']} vertices ({report['interior_vertices']} interior), "
        f"{report['edges']} edges ({assign}), {report['faces']} faces, {report['holes']} holes"
    )
    snapping = report.get("import", {}).get("snapping")
    if snapping:
        from fabkit.planar import snap_summary

        console.print(snap_summary(snapping))
    curves = report.get("import", {}).get("curves")
    if curves:
        console.print(
            f"curves: {curves.get('curved_creases', 0)} crease(s) and {curves.get('curved_boundary', 0)} "
            f"boundary edge(s) are chords of curves; {curves.get('facet_edges_added', 0)} facet edge(s) added"
        )
    table = Table(show_edge=False, header_style="bold")
    for col in ("check", "result", "checked", "worst", "tolerance", "offenders"):
        table.add_column(col)
    for name in ("kawasaki", "maekawa", "developability", "planarity", "isometry"):
        r = report.get(name)
        if r is None:
            continue
        failing = r.get("failing_vertices", r.get("failing_faces", []))
        kind = "vertices" if "failing_vertices" in r else "faces"
        shown = ", ".join(map(str, failing[:10])) + (f" ... (+{len(failing) - 10})" if len(failing) > 10 else "")
        table.add_row(
            name,
            "ok" if r["ok"] else "FAIL",
            str(r["checked"]),
            f"{r['worst']:.3g} {r['unit']}",
            f"{r['tolerance']:.3g}",
            f"{kind} {shown}" if failing else "-",
        )
    console.print(table)
    dof = report["dof_count"]
    console.print(
        f"DOF count (triangulated): E_in {dof['edges_interior']} - 3 x V_in {dof['vertices_interior']}"
        f" - 6 x H {dof['holes']} = {dof['dof']}"
    )
    if "rigid_dof" in report:
        rigid = report["rigid_dof"]
        console.print(
            f"rigid DOF at this state (E_in - rank C): {rigid['dof']}"
            if rigid["dof"] is not None
            else f"rigid DOF: not available ({rigid['reason']})"
        )
    console.print("all checks hold" if report["ok"] else "violations found")


# -------------------------------------------------------------------- fold
def _parse_indices(text: Optional[str], option: str) -> Optional[list[int]]:
    if not text:
        return None
    try:
        return [int(t) for t in text.replace(" ", "").split(",") if t]
    except ValueError:
        raise InputError(f"{option} takes comma-separated edge indices, got {text!r}") from None


@app.command("fold")
def fold_command(
    source: Path = typer.Argument(..., metavar="IN", help=INPUT_HELP),
    percent: float = typer.Option(100.0, "--percent", "-p", help="How far to fold, 0-100: the crease furthest along reaches P% of its target."),
    frames: int = typer.Option(1, "--frames", "-n", help="States to write along the motion (the last is the key frame)."),
    output: Path = typer.Option(..., "-o", "--output", help="Folded FOLD (.fold), or a mesh of the final state (.obj/.stl)."),
    rigid_facets: bool = typer.Option(False, "--rigid-facets", help="Keep F (facet) edges flat (compliant: give them the facet stiffness)."),
    drive: Optional[str] = typer.Option(None, "--drive", help="Drive only these creases (edge indices, comma-separated; rigid model)."),
    model: str = typer.Option("rigid", "--model", help="rigid (Tachi), compliant (bar and hinge: facets may stretch and bend a little) or auto (rigid when a rigid motion exists, else compliant)."),
    material: str = typer.Option("paper", "--material", "-m", help="Compliant model's stiffness preset: paper, cardboard or plywood."),
    steps: int = typer.Option(20, "--steps", help="Compliant model: load steps from flat to P% (frame percents are added)."),
    facet_stiffness: Optional[float] = typer.Option(None, "--facet-stiffness", help="Compliant model: panel bending stiffness, N mm/rad per mm [default: the material's; paper 1, creases 0.01]."),
    report: Optional[Path] = typer.Option(None, "--report", help="JSON: model, per-face strain, per-crease angle error, energy and Newton iterations per load step."),
    tol: Optional[float] = _tol_option(),
) -> None:
    """Fold a crease pattern: rigid origami simulation (Tachi) or a compliant bar-and-hinge model.

    \b
    Examples:
      fabkit fold miura.fold --percent 60 -o folded.fold
      fabkit fold cp.svg --percent 90 --frames 30 -o motion.fold
      fabkit fold crane.svg --model auto --percent 90 -o crane.fold --report r.json
    """
    if not 0.0 < percent <= 100.0:
        raise InputError(f"--percent must be in (0, 100], got {percent:g}")
    _checked_model(model)
    if steps < 1:
        raise InputError(f"must be at least 1, got {steps}", where="--steps")
    _checked_frames(frames)
    from fabkit.io import read_crease_pattern, write
    from fabkit.io.atomic import atomic_open, distinct_outputs

    distinct_outputs({"-o": output, "--report": report})
    cp = read_crease_pattern(source, tolerance=_checked_tol(tol))
    drive_edges = _parse_indices(drive, "--drive")
    motion, used, why = fold_by_model(
        cp, where=str(source), percent=percent, frames=frames, model=model, drive=drive_edges, rigid_facets=rigid_facets,
        material=material, steps=steps, facet_stiffness=facet_stiffness,
    )
    write(output, motion)
    if report is not None:
        from fabkit.compliant import motion_report

        with atomic_open(report, "w", encoding="utf-8") as handle:
            json.dump(motion_report(motion), handle, indent=1)
    extra = ""
    if used == "compliant":
        r = motion.report  # type: ignore[attr-defined]
        flipped = r["flipped_creases"]
        extra = (
            f"; max strain {r['max_strain']:.3g}, max crease angle error {r['max_angle_error_deg']:.3g} deg"
            + (f"; creases {', '.join(map(str, flipped[:8]))}{' ...' if len(flipped) > 8 else ''} flipped sign" if flipped else "")
        )
    typer.echo(
        f"{source}: folded to {motion.percents[-1]:.4g}% in {len(motion)} frame(s), {used} model{why if model == 'auto' else ''}"
        f"{extra} -> {output}"
    )


def fold_by_model(
    cp: Any, *, where: str, percent: float, frames: int, model: str = "rigid", drive: Optional[list[int]] = None,
    rigid_facets: bool = False, material: str = "paper", steps: int = 20, facet_stiffness: Optional[float] = None,
) -> tuple[Any, str, str]:
    """Fold as ``fabkit fold --model`` does: ``(motion, model used, why)``; ``why`` says why
    ``auto`` fell back to the compliant model ("" otherwise). Refuses a pattern over the folding
    limits (``where`` names its file). Shows progress on a terminal."""
    from fabkit import limits
    from fabkit.errors import NotRigidlyFoldable
    from fabkit.rigid import fold

    limits.FOLD_VERTICES.check(cp.num_vertices, where=where, what="vertex count for folding")
    _checked_frames(frames, cp.num_vertices)
    used, why = model, ""
    if model in ("rigid", "auto"):
        try:
            with _progress("folding", total=percent) as bar:
                motion = fold(cp, percent=percent, frames=frames, drive=drive, rigid_facets=rigid_facets, progress=bar)
            used = "rigid"
        except NotRigidlyFoldable as err:
            if model == "rigid":
                raise NotRigidlyFoldable(
                    f"{err}; try --model auto (compliant: facets may bend, and it says how much), "
                    "or fabkit freeform --fix for a drawing whose coordinates were rounded",
                    percent=err.percent, vertex=err.vertex,
                ) from err
            used, why = "compliant", f" (no rigid motion: {err})"
    if used == "compliant":
        from fabkit.compliant import fold as fold_compliant
        from fabkit.compliant import preset

        with _progress("folding (compliant)", total=percent) as bar:
            motion = fold_compliant(
                cp, percent=percent, frames=frames, drive=drive, rigid_facets=rigid_facets, progress=bar,
                stiffness=preset(material).with_(facet=facet_stiffness), steps=steps,
            )
    return motion, used, why


class _progress:
    """A rich progress bar on a terminal (stderr); a no-op callback when piped."""

    def __init__(self, label: str, total: float = 100.0) -> None:
        self.label = label
        self.total = total
        self._bar = None

    def __enter__(self) -> Callable[[float], None]:
        if not sys.stderr.isatty():
            return lambda percent: None
        from rich.progress import Progress

        self._bar = Progress(transient=True)
        self._bar.__enter__()
        task = self._bar.add_task(self.label, total=self.total)
        return lambda percent: self._bar.update(task, completed=float(percent))

    def __exit__(self, *exc: Any) -> None:
        if self._bar is not None:
            self._bar.__exit__(*exc)


# ---------------------------------------------------------------- softfold
@app.command()
def softfold(
    source: Path = typer.Argument(..., metavar="MAP", help="Fold map: .json (or .svg with data-magnitude / data-sharpness)"),
    output: Path = typer.Option(..., "-o", "--output", help="Folded sheet: .fold (folded + creasePattern frames) or .obj"),
    post: bool = typer.Option(False, "--post", help="Relax by shape-matching dynamics after the global folding."),
    report: Optional[Path] = typer.Option(None, "--report", help="JSON: counts, timings, Gauss curvature and ARAP measures."),
) -> None:
    """Soft folding (Zhu, Igarashi, Mitani 2013): fold map -> fold field -> folded thin plate.

    \b
    Examples:
      fabkit softfold map.json -o folded.fold --report r.json
      fabkit softfold map.json -o folded.obj --post
    """
    from fabkit.softfold import softfold as fold_map_to_shape
    from fabkit.softfold import write_report, write_result

    if output.suffix.lower() not in (".fold", ".obj"):
        raise InputError(f"soft folding writes .fold or .obj, not {output.suffix or 'no suffix'!r}", where=str(output))
    result = fold_map_to_shape(source, post=post)
    write_result(output, result)
    if report is not None:
        write_report(report, result)
    typer.echo(f"{source}: {result.summary()} -> {output}")


# ------------------------------------------------------------------ panels
@app.command()
def panels(
    source: Path = typer.Argument(..., metavar="IN", help="Crease pattern (folded by the rigid solver) or a folded FOLD with frames"),
    thickness: float = typer.Option(..., "--thickness", "-t", help="Ply thickness, mm."),
    percent: float = typer.Option(..., "--percent", "-p", help="Fold range: trim so panels fold to this percent."),
    step: Path = typer.Option(..., "--step", help="Output STEP file (one product per ply)."),
    hinge: float = typer.Option(0.0, "--hinge", help="Hinge-layer thickness, mm (adds h/2 to the trim depth)."),
    style: str = typer.Option("two-ply", "--style", help="two-ply (constant thickness) or tapered."),
    report: Optional[Path] = typer.Option(None, "--report", help="JSON report: per panel area, volume, setbacks, collisions."),
    picture: Optional[Path] = typer.Option(None, "--png", help="Picture of the panels at the final state [default: beside the STEP]."),
    check_collisions: bool = typer.Option(False, "--check-collisions", help="Check every ply pair over 50 states of the motion."),
    until_collision: bool = typer.Option(False, "--until-collision", help="Find the largest collision-free percent."),
    panel_tol: float = typer.Option(0.1, "--panel-tol", help="Largest distance, mm, of a panel's folded vertices from its best rigid placement (a compliant fold's panels bend a little); beyond it the run is refused, naming the panel."),
) -> None:
    """Volume-trimmed thick panels (Tachi) as B-rep solids, STEP, collision checks.

    Exit status 1 when a collision is found, 2 on bad input (e.g. a thickness
    the fold range cannot take; no STEP is written then).

    \b
    Examples:
      fabkit panels miura.fold --thickness 3 --percent 70 --step panels.step
      fabkit panels cp.fold -t 6 -p 90 --step p.step --report r.json --check-collisions
    """
    _finite(thickness, "--thickness", positive=True)
    _finite(percent, "--percent")
    _finite(hinge, "--hinge", minimum=0.0)
    from thick_panels.command import default_picture, panels_command

    collided = False
    for line in panels_command(
        source,
        thickness,
        percent=percent,
        step=step,
        hinge=hinge,
        style=style,
        report=report,
        picture=picture or default_picture(step),
        check_collisions=check_collisions,
        until_collision=until_collision,
        panel_tol=panel_tol,
    ):
        collided = collided or line == "collision found"
        typer.echo(line)
    raise typer.Exit(1 if collided else 0)


# --------------------------------------------------------------------- cut
@app.command()
def cut(
    source: Path = typer.Argument(..., metavar="IN", help="Crease pattern (folded by the rigid solver) or a folded FOLD"),
    output: Path = typer.Option(..., "-o", "--output", help="OUT.dxf: writes OUT-1.dxf, OUT-2.dxf ... (one per sheet), OUT-hinge.dxf, previews, OUT-parts.csv"),
    thickness: Optional[float] = typer.Option(None, "--thickness", "-t", help="Ply thickness, mm [default: the material's]."),
    percent: float = typer.Option(100.0, "--percent", "-p", help="Trim for the fold range up to P% of the motion."),
    material: str = typer.Option("plywood", "--material", "-m", help="cardboard, cardboard-3mm, plywood, plywood-12mm, mdf-3mm, or one from --materials."),
    sheet: str = typer.Option("600x400", "--sheet", help="Stock sheet W x H, mm, e.g. 600x400."),
    kerf: Optional[float] = typer.Option(None, "--kerf", help="Kerf to compensate, mm (0: none) [default: the material's]."),
    style: Optional[str] = typer.Option(None, "--style", help="parts, score or vgroove [default: by the material's hinge type]."),
    materials: Optional[Path] = typer.Option(None, "--materials", help="TOML file adding or overriding material presets."),
    previews: bool = typer.Option(True, "--previews/--no-previews", help="Also write SVG/PNG previews and the assembly map."),
    panel_tol: float = typer.Option(0.1, "--panel-tol", help="Largest distance, mm, of a panel's folded vertices from its best rigid placement (a compliant fold's panels bend a little); beyond it the run is refused, naming the panel."),
) -> None:
    """DXF cut sheets (R2010, mm) for a laser cutter or CNC router, nested onto stock sheets.

    One DXF per sheet: -o job.dxf writes job-1.dxf, job-2.dxf, ..., job-hinge.dxf (the
    hinge layer), an SVG and PNG preview of each, job-parts.csv and job-assembly.png/.pdf.

    \b
    Examples:
      fabkit cut miura.fold --material plywood --percent 60 --sheet 600x400 -o out/job.dxf
      fabkit cut cp.fold -m cardboard --style score -o out/sheet.dxf
    """
    _finite(thickness, "--thickness", positive=True)
    _finite(percent, "--percent")
    _finite(kerf, "--kerf", minimum=0.0)
    if materials is not None:
        from fabkit.io.validate import check_regular_file

        check_regular_file(materials)  # not /dev/zero, a pipe or a directory; within the size limit
    from cutfiles.command import cut_command

    for line in cut_command(
        source,
        output,
        material=material,
        thickness=thickness,
        percent=percent,
        sheet=sheet,
        kerf=kerf,
        style=style,
        materials_file=materials,
        previews=previews,
        panel_tol=panel_tol,
    ):
        typer.echo(line)


# ------------------------------------------------------------------ render
@app.command()
def render(
    source: Path = typer.Argument(..., metavar="IN", help=INPUT_HELP),
    output: Path = typer.Option(..., "-o", "--output", help="Picture: .png or .svg (pattern or folded state), .gif (motion)"),
    indices: bool = typer.Option(False, "--indices", help="Label vertex indices (crease patterns)."),
    flat: bool = typer.Option(False, "--flat", help="Draw the crease pattern of a folded file."),
    tol: Optional[float] = _tol_option(),
) -> None:
    """Draw a crease pattern, a folded state, or animate a motion.

    \b
    Examples:
      fabkit render cp.fold -o cp.png
      fabkit render folded.fold -o folded.png
      fabkit render folded.fold -o motion.gif
    """
    from fabkit.io import read
    from fabkit.model import CreasePattern, Motion
    from fabkit.render import render as draw

    from fabkit import limits

    obj = read(source, tolerance=_checked_tol(tol))
    if isinstance(obj, Motion) and output.suffix.lower() == ".gif" and not flat:
        limits.FRAMES.check(len(obj), where=str(source), what="GIF frames")
    if isinstance(obj, Motion):
        if flat:
            obj = obj.crease_pattern
        elif output.suffix.lower() != ".gif":
            obj = obj.final
    if indices and not isinstance(obj, CreasePattern):
        raise InputError("--indices labels crease patterns; add --flat to draw a folded file's pattern")
    draw(obj, output, **({"show_indices": True} if indices else {}))
    typer.echo(f"{source} -> {output}")


# -------------------------------------------------------------------- demo
@app.command()
def demo(
    output: Path = typer.Option(Path("out"), "-o", "--output", help="Directory for the demo's files."),
) -> None:
    """The whole pipeline on a built-in Miura-ori: generate, check, render (and fold where available).

    Example: fabkit demo -o out
    """
    from fabkit.demo import run_demo

    for line in run_demo(output):
        typer.echo(line)


# ---------------------------------------------------------------- freeform
@app.command("freeform")
def freeform_command(
    source: Path = typer.Argument(..., metavar="IN", help=INPUT_HELP),
    output: Path = typer.Option(..., "-o", "--output", help="FOLD file (.fold): the designed folded state and its developed creasePattern frame."),
    target: Optional[str] = typer.Option(None, "--target", help="Attract every vertex to sphere:R, cylinder:R (axis along y), hypar:k (1/length) or hyperboloid:a,c (axis along y), placed at the folded sheet's centroid (tops touching it); or a triangle mesh MESH.obj in the folded start's frame."),
    drag: Optional[list[str]] = typer.Option(None, "--drag", help="V:x,y,z: pull vertex V toward the point (the folded start's frame, base face in place as in `fabkit fold`); repeatable."),
    fix: bool = typer.Option(False, "--fix", help="Repair a drawing that is almost foldable (rounded or jittered coordinates): the nearest exactly flat- and rigid-foldable pattern."),
    steps: int = typer.Option(20, "--steps", help="Constrained design steps toward --target / --drag."),
    percent: float = typer.Option(20.0, "--percent", help="How far the sheet is folded before the constraints are imposed, 0-100."),
    keep_signs: Optional[float] = typer.Option(None, "--keep-signs", help="DEG: every mountain keeps a fold angle <= -DEG, every valley >= DEG, at every design step (active-set inequalities; 0: signs only)."),
    picture: Optional[Path] = typer.Option(None, "--png", help="Also draw the designed folded state: .png (or .svg)."),
    tol: Optional[float] = _tol_option(),
) -> None:
    """Freeform origami (Tachi): design a folded form that stays developable, flat- and rigid-foldable.

    Every step keeps developability (2 pi - sum of angles), flat-foldability (Kawasaki's
    alternating sum) and planar quads to 1e-12. One summary line: residuals, the
    largest vertex move of the developed pattern, RMS distance to the target.

    \b
    Examples:
      fabkit freeform drawing.fold --fix -o repaired.fold
      fabkit freeform miura.fold --target sphere:300 --steps 30 -o dome.fold
      fabkit freeform miura.fold --drag 12:40,30,25 -o dragged.fold
      fabkit freeform miura.fold --target hypar:0.002 --keep-signs 1 -o saddle.fold --png saddle.png
    """
    import math

    import numpy as np

    from fabkit.io import read_crease_pattern, write

    if Path(output).suffix.lower() != ".fold":
        raise InputError(f"writes a FOLD file (.fold), got {str(output)!r}", where="-o")
    if not (math.isfinite(percent) and 0.0 < percent < 100.0):
        raise InputError(f"must be in (0, 100), got {percent:g}", where="--percent")
    if not 0 <= steps <= 10_000:
        raise InputError(f"must be in [0, 10000], got {steps}", where="--steps")
    if not (fix or target or drag):
        raise InputError("nothing to do: give --fix, --target SURFACE or --drag V:x,y,z")
    if picture is not None and Path(picture).suffix.lower() not in (".png", ".svg"):
        raise InputError(f"draws a .png or .svg, got {str(picture)!r}", where="--png")
    if keep_signs is not None and not (math.isfinite(keep_signs) and 0.0 <= keep_signs < 180.0):
        raise InputError(f"must be in [0, 180) degrees, got {keep_signs:g}", where="--keep-signs")
    from fabkit import freeform

    cp = read_crease_pattern(source, tolerance=_checked_tol(tol))
    drags = [freeform.parse_drag(t, cp.num_vertices) for t in (drag or [])]
    if target is not None:
        freeform.parse_surface(target, [0.0, 0.0, 0.0])  # refuse a bad surface before any work
    where = str(source)
    if target is None and not drags:
        result = freeform.repair(cp, percent=percent, where=where)
        state, moves, residuals, distance = result.state, result.moves, result.residuals, None
        worst = max(residuals.values())
    else:
        with _progress("freeform", total=max(steps, 1)) as report:
            result = freeform.design(
                cp, target=target, drags=drags, steps=steps, percent=percent,
                progress=lambda k, X: report(k), where=where,
                keep_signs=None if keep_signs is None else math.radians(keep_signs),
            )
        state, moves, residuals, distance = result.state, result.moves, result.residuals, result.rms_distance
        worst = result.worst_step_residual
    write(output, state)
    if picture is not None:
        from fabkit.render import render_folded

        render_folded(state, picture, title=f"{Path(source).name} (freeform)")
    unit = cp.frame_unit
    parts = [
        f"max |G| {residuals.get('developability', 0.0):.2g} rad",
        f"|F| {residuals.get('flat_foldability', 0.0):.2g} rad",
        f"planarity {residuals.get('planarity', 0.0):.2g}",
        f"worst step {worst:.2g}",
        f"largest move {float(moves.max(initial=0.0)):.4g} {unit} (vertex {int(np.argmax(moves)) if len(moves) else 0})",
    ]
    if distance is not None:
        parts.append(f"RMS distance to {target} {distance:.4g} {unit}")
    if target is not None or drags:
        parts.append(f"{len(result.log.residuals)} steps" + (f" ({result.log.stopped})" if result.log.stopped else ""))
    if (target is not None or drags) and keep_signs is not None and result.log.held:
        parts.append(f"{result.log.held[-1]} fold-angle bounds held")
    if (target is not None or drags) and result.collapsed:
        parts.append("collapsed degenerate edges " + ", ".join(f"{a}-{b}" for a, b in result.collapsed)
                     + " (the output is the triangulated sheet, vertices renumbered)")
    shown = f"{output}" + (f", {picture}" if picture is not None else "")
    typer.echo(f"{source}: {'repaired' if fix and not (target or drags) else 'designed'}: " + ", ".join(parts) + f" -> {shown}")


# -------------------------------------------------------------------- view
@app.command("view")
def view(
    source: Path = typer.Argument(..., metavar="IN", help="Crease pattern (folded as `fabkit fold` does) or a FOLD file that holds a motion (frames)."),
    percent: Optional[float] = typer.Option(None, "--percent", "-p", help="Fold a crease pattern to P% [default: 100]; a file's motion is cut at P%."),
    model: str = typer.Option("auto", "--model", help="Folding a crease pattern: rigid, compliant or auto (as `fabkit fold --model`)."),
    frames: int = typer.Option(40, "--frames", "-n", help="States folded along the motion; the slider interpolates between them."),
    thickness: float = typer.Option(3.0, "--thickness", "-t", help="Ply thickness of the thick panels, mm."),
    trim: Optional[float] = typer.Option(None, "--trim", help="Percent the thick panels are volume-trimmed for: free up to it, colliding beyond [default: the motion's end, at most 90]."),
    panels: bool = typer.Option(False, "--panels", help="Show the thick panels from the start (also in --export)."),
    port: int = typer.Option(8080, "--port", help="Port to serve on (the next free one if taken; 0: any free port)."),
    host: str = typer.Option("127.0.0.1", "--host", help="Address to listen on (0.0.0.0: every interface)."),
    export: Optional[Path] = typer.Option(None, "--export", help="Write a self-contained HTML page of the motion instead of serving."),
    no_browser: bool = typer.Option(False, "--no-browser", help="Do not open a web browser."),
    tol: Optional[float] = _tol_option(),
) -> None:
    """A local web viewer (viser): fold slider, crease pattern beside the folded state, thick panels,
    collisions, strain colours, export of the current state (FOLD, OBJ, STEP).

    Needs the extra `view` (pip install 'fabkit[view]'); no network.

    \b
    Examples:
      fabkit view miura.fold
      fabkit view cp.svg --model compliant --percent 80 --port 8090
      fabkit view folded.fold --export motion.html
    """
    _checked_model(model)
    _checked_frames(frames)
    _finite(thickness, "--thickness", positive=True)
    from fabkit.view.command import view_command

    def fold_it(cp: Any) -> tuple[Any, str, str]:
        return fold_by_model(cp, where=str(source), percent=100.0 if percent is None else percent, frames=frames,
                             model=model)

    for line in view_command(
        source, fold_it, percent=percent, thickness=thickness, trim=trim, panels=panels, host=host, port=port,
        export=export, browser=not no_browser, tolerance=_checked_tol(tol),
    ):
        typer.echo(line)


# ---------------------------------------------------------------- origamize
@app.command("origamize")
def origamize_command(
    mesh: Path = typer.Argument(..., metavar="MESH", help="Oriented polygon surface: .obj (polygons kept), .stl or .ply (trimesh)."),
    output: Path = typer.Option(..., "-o", "--output", help="Crease pattern FOLD file (.fold)."),
    folded: Optional[Path] = typer.Option(None, "--folded", help="Also write the folded form (.fold: foldedForm + creasePattern frames)."),
    svg: Optional[Path] = typer.Option(None, "--svg", help="Also draw the crease pattern as .svg."),
    png: Optional[Path] = typer.Option(None, "--png", help="Also draw the crease pattern as .png (and the folded form beside it as NAME-folded.png with --folded)."),
    cut: Optional[str] = typer.Option(None, "--cut", help="Open a closed or higher-genus surface: 'auto' (shortest cut tree through the vertices of largest curvature) or vertex paths 'V1,V2,...;W1,W2,...' along mesh edges."),
    margin: float = typer.Option(0.05, "--margin", help="Widest tuck width sought at every tuck end, as a share of the mean edge length."),
) -> None:
    """Origamizer (Tachi): a polyhedral surface -> a crease pattern whose tucks fold behind it.

    \b
    Examples:
      fabkit origamize mask.obj -o mask.fold --png mask.png
      fabkit origamize cube.obj --cut auto -o cube.fold --folded cube-folded.fold
    """
    from fabkit.origamizer.command import run

    for line in run(mesh, output, folded=folded, svg=svg, png=png, cut=cut, margin=margin):
        typer.echo(line)


# -------------------------------------------------------------------- main
def main(argv: Optional[list[str]] = None) -> None:
    """Entry point: run one command; exit with its status.

    All the command's outputs are staged (:func:`fabkit.io.atomic.staged_outputs`):
    they appear together when it succeeds (exit 0, or 1 for "violations
    found"), and a failed run leaves every output as it was. FabkitError,
    OSError and usage errors become one line on stderr and exit 2; Ctrl-C one
    line and exit 130; ``--help`` and a bare ``fabkit`` print help, exit 0.

    Warnings (fabkit's own, and numpy's overflow/invalid-value warnings on
    hostile numbers) are held until the command ends: a run that succeeds
    prints each once as ``fabkit: warning: ...``; a run that fails prints only
    its one error line.
    """
    import warnings

    held: list[str] = []
    previous = warnings.showwarning

    def hold(message, category, filename, lineno, file=None, line=None) -> None:  # noqa: ANN001
        held.append(" ".join(str(message).split()))

    warnings.showwarning = hold
    try:
        code = _run(argv)
    finally:
        warnings.showwarning = previous
    if code in (0, 1):
        for text in dict.fromkeys(held):
            typer.echo(f"fabkit: warning: {text}", err=True)
    sys.exit(code)


class _Failed(Exception):
    """A command that ended with an exit status above 1: its staged outputs are discarded."""

    def __init__(self, code: int) -> None:
        super().__init__(code)
        self.code = code


def _run(argv: Optional[list[str]]) -> int:
    """Run the app in one output stage; the exit status."""
    from fabkit.io.atomic import staged_outputs

    clicks = _click_exceptions()
    try:
        with staged_outputs():
            code = app(args=argv, standalone_mode=False, prog_name="fabkit")
            code = code if isinstance(code, int) and not isinstance(code, bool) else 0
            if code not in (0, 1):
                raise _Failed(code)
        return code
    except _Failed as failed:
        if failed.code == 130:
            _echo_err("interrupted")
        return failed.code
    except KeyboardInterrupt:
        _echo_err("interrupted")
        return 130
    except clicks.UsageError as err:
        if isinstance(err, getattr(clicks, "NoArgsIsHelpError", ())):
            typer.echo(err.ctx.get_help())
            return 0
        _echo_err(_usage_message(err))
        return 2
    except clicks.ClickException as err:
        _echo_err(_sentence(err.format_message()))
        return err.exit_code if err.exit_code != 0 else 2
    except typer.Abort:
        _echo_err("aborted")
        return 1
    except FabkitError as err:
        _echo_err(str(err))
        return 2
    except (OSError, MemoryError) as err:
        _echo_err(_os_message(err))
        return 2


def _click_exceptions() -> Any:
    """The module of the click exceptions typer raises (vendored in typer >= 0.2x, else click's)."""
    try:
        from typer._click import exceptions
    except ImportError:  # pragma: no cover - typer with click as a dependency
        from click import exceptions
    return exceptions


def _os_message(err: BaseException) -> str:
    """``path: reason`` of an OSError (``reason`` of anything else)."""
    name = getattr(err, "filename", None)
    reason = err.strerror if isinstance(err, OSError) and err.strerror else str(err)
    return f"{name}: {reason}" if name else reason


def _sentence(text: str) -> str:
    """One line, lower-case start, no closing full stop: ``No such command 'x'.`` -> ``no such command 'x'``."""
    text = " ".join(str(text).split())
    if text[:1].isupper() and not text[1:2].isupper():
        text = text[0].lower() + text[1:]
    return text[:-1] if text.endswith(".") else text


def _param_name(param: Any) -> str:
    """An option by its long name (``--percent``), an argument by its metavar (``IN``)."""
    opts = list(getattr(param, "opts", None) or ())
    if getattr(param, "param_type_name", "") == "argument" or not opts:
        return str(getattr(param, "metavar", None) or getattr(param, "name", "") or "").upper()
    return max(opts, key=lambda o: (o.startswith("--"), len(o)))


_VALUE_KINDS = {
    "float_parsing": "a number",
    "float_type": "a number",
    "finite_number": "a finite number",
    "int_parsing": "an integer",
    "int_from_float": "an integer",
    "int_type": "an integer",
    "bool_parsing": "true or false",
    "bool_type": "true or false",
}
"""What a value should have been, by pydantic's error type (typer >= 0.2x converts values with pydantic)."""


def _bad_value(err: Any) -> str:
    """What is wrong with a parameter's value: ``'abc' is not a number``."""
    cause = err.__cause__
    errors = getattr(cause, "errors", None)
    if callable(errors):
        try:
            first = errors()[0]
        except Exception:  # noqa: BLE001 - not pydantic's
            first = None
        if isinstance(first, dict) and "input" in first:
            kind = _VALUE_KINDS.get(str(first.get("type")))
            if kind is not None:
                return f"{first['input']!r} is not {kind}"
            return f"{first['input']!r}: {_sentence(first.get('msg', err.message))}"
    return _sentence(err.message)


def _usage_message(err: Any) -> str:
    """One line for a click usage error: ``--percent: 'abc' is not a number``, ``missing option -o / --output``."""
    clicks = _click_exceptions()
    param = getattr(err, "param", None)
    if isinstance(err, clicks.MissingParameter):
        if param is None:
            return _sentence(err.format_message())
        kind = getattr(param, "param_type_name", "parameter")
        names = " / ".join(getattr(param, "opts", None) or ()) if kind == "option" else _param_name(param)
        return f"missing {kind} {names or _param_name(param)}"
    if isinstance(err, clicks.BadParameter) and param is not None:
        return f"{_param_name(param)}: {_bad_value(err)}"
    if isinstance(err, clicks.NoSuchOption):
        maybe = sorted(getattr(err, "possibilities", None) or ())
        return f"no such option {err.option_name}" + (f" (did you mean {' or '.join(maybe)}?)" if maybe else "")
    message = _sentence(err.message)
    ctx = getattr(err, "ctx", None)
    if message.startswith("no such command") and ctx is not None:
        commands = ctx.command.list_commands(ctx) if hasattr(ctx.command, "list_commands") else []
        if commands:
            message += f"; {ctx.command_path} has {', '.join(commands)}"
    return message


if __name__ == "__main__":  # pragma: no cover
    main()
