"""Seeds read from a file (``granular.initial_state``): a run's ``state_final.npz``, a CSV table or a LAMMPS
data file, checked against the part before they become the scene's disks.

Formats (all SI: m, m/s, rad/s):

* ``.npz``: the ``state_final.npz`` a run writes. Arrays ``position`` (N,2) and ``radius`` (N,), optional
  ``velocity`` (N,2), ``angular_velocity`` (N,), ``angle`` (N,) and ``alive`` (N,) bool; only the live seeds
  are read (the others left the domain or were still waiting in an inlet). ``radius`` is each seed's bounding
  radius, so the file describes disks: a clump run's state comes back as disks.
* ``.csv``: a header row naming the columns ``x, y, radius`` and optionally ``vx, vy, omega, angle,
  material`` (any order); ``#`` starts a comment line. ``material``, when given, must name the design's seed
  material (``granular.material``), since a design has one seed material.
* LAMMPS data file (``.data``, ``.lmp``, ``.dat``, ``.lammps``), as ``write_data`` writes it for
  ``atom_style sphere`` with ``units si``: ``Atoms`` lines ``id type diameter density x y z [ix iy iz]``,
  optional ``Velocities`` lines ``id vx vy vz wx wy wz``. x, y, the diameter, vx, vy and wz are used; the
  atom type and density are not (the seeds take ``granular.material``).

Checks (each a `UserError` naming the file and the row): values finite, radius positive and inside the size
range ``granular.size`` allows (the truncation of `workbench.seeds.sample_sizes`), centre inside the domain,
not inside a solid body, no overlap with a wall or with another seed deeper than ``MAX_OVERLAP`` of the
radius.
"""
from __future__ import annotations

import csv
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from workbench.errors import UserError

MAX_OVERLAP = 0.05  # fraction of a seed's radius: deeper overlaps would fling seeds apart at the first step
CSV_REQUIRED = ("x", "y", "radius")
CSV_OPTIONAL = ("vx", "vy", "omega", "angle", "material")
LAMMPS_SUFFIXES = (".data", ".lmp", ".dat", ".lammps")
SHOWN_ROWS = 5  # rows listed in an error


@dataclass
class ParticleState:
    """Disks read from a state file, SI; ``rows`` names each disk's place in the file for error messages."""

    path: Path
    position: np.ndarray  # (N,2)
    radius: np.ndarray  # (N,)
    velocity: np.ndarray  # (N,2)
    angular_velocity: np.ndarray  # (N,)
    angle: np.ndarray  # (N,)
    rows: list[str]
    materials: list[str] | None = None  # per disk (CSV ``material`` column), else None

    @property
    def n(self) -> int:
        return len(self.radius)


def state_format(path: Path, given: str = "auto") -> str:
    if given != "auto":
        return given
    suffix = path.suffix.lower()
    if suffix == ".npz":
        return "npz"
    if suffix == ".csv":
        return "csv"
    if suffix in LAMMPS_SUFFIXES:
        return "lammps"
    raise UserError(f"cannot tell the format of {path.name} from its extension; name it .npz, .csv or "
                    f"{'/'.join(LAMMPS_SUFFIXES)}, or set granular.initial_state.format to npz, csv or lammps",
                    file=str(path))


def read_state(path: str | Path, format: str = "auto") -> ParticleState:
    """The disks in the state file at ``path`` (``format``: auto, npz, csv or lammps)."""
    path = Path(path)
    if not path.is_file():
        raise UserError("granular.initial_state.file: file not found (the path is relative to the design "
                        "file's folder)", file=str(path))
    kind = state_format(path, format)
    state = {"npz": _read_npz, "csv": _read_csv, "lammps": read_lammps_data}[kind](path)
    if state.n == 0:
        raise UserError("the state file holds no (live) particles", file=str(path))
    _check_numbers(state)
    return state


# --------------------------------------------------------------------------------------------- readers
def _read_npz(path: Path) -> ParticleState:
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {key: np.asarray(data[key]) for key in data.files}
    except Exception as error:  # a truncated or foreign file: numpy raises many kinds
        raise UserError(f"cannot read it as a NumPy .npz archive ({error}); give a run's state_final.npz",
                        file=str(path)) from None
    missing = [key for key in ("position", "radius") if key not in arrays]
    if missing:
        raise UserError(f"has no array {' or '.join(missing)} (it holds {', '.join(sorted(arrays)) or 'nothing'}); "
                        "give a run's state_final.npz", file=str(path))
    position = np.asarray(arrays["position"], dtype=float)
    if position.ndim != 2 or position.shape[1] != 2:
        raise UserError(f"array position must be (N, 2), got shape {position.shape}", file=str(path))
    n = len(position)
    shapes = {"radius": (n,), "velocity": (n, 2), "angular_velocity": (n,), "angle": (n,), "alive": (n,)}
    for key, shape in shapes.items():
        if key in arrays and arrays[key].shape != shape:
            raise UserError(f"array {key} has shape {arrays[key].shape}, but position holds {n} particles "
                            f"(expected {shape})", file=str(path))
    alive = np.asarray(arrays.get("alive", np.ones(n, bool)), dtype=bool)
    index = np.flatnonzero(alive)
    take = lambda key, default: np.asarray(arrays[key], float)[index] if key in arrays else default  # noqa: E731
    k = len(index)
    return ParticleState(path=path, position=position[index], radius=take("radius", None),
                         velocity=take("velocity", np.zeros((k, 2))),
                         angular_velocity=take("angular_velocity", np.zeros(k)), angle=take("angle", np.zeros(k)),
                         rows=[f"particle {i}" for i in index])


def _read_csv(path: Path) -> ParticleState:
    with open(path, newline="", encoding="utf-8-sig") as handle:
        lines = [(number, line) for number, line in enumerate(handle, start=1)
                 if line.strip() and not line.lstrip().startswith("#")]
    if not lines:
        raise UserError(f"is empty; the first row must name the columns, e.g. {', '.join(CSV_REQUIRED)}",
                        file=str(path))
    table = list(csv.reader(line for _, line in lines))
    header = [name.strip().lower() for name in table[0]]
    header_line = lines[0][0]
    unknown = [name for name in header if name not in CSV_REQUIRED + CSV_OPTIONAL]
    missing = [name for name in CSV_REQUIRED if name not in header]
    twice = sorted({name for name in header if header.count(name) > 1})
    if unknown or missing or twice:
        problems = ([f"unknown column {name!r}" for name in unknown] + [f"missing column {name!r}" for name in missing]
                    + [f"column {name!r} appears twice" for name in twice])
        raise UserError(f"line {header_line}: the header must name the columns {', '.join(CSV_REQUIRED)} and "
                        f"optionally {', '.join(CSV_OPTIONAL)} (SI: m, m/s, rad/s)", file=str(path),
                        problems=problems)
    numeric = [name for name in header if name != "material"]
    values = {name: [] for name in numeric}
    materials: list[str] | None = [] if "material" in header else None
    rows = []
    for (number, _), cells in zip(lines[1:], table[1:]):
        if len(cells) != len(header):
            raise UserError(f"line {number}: {len(cells)} values for the {len(header)} columns "
                            f"{', '.join(header)}", file=str(path))
        record = dict(zip(header, (cell.strip() for cell in cells)))
        for name in numeric:
            try:
                values[name].append(float(record[name]))
            except ValueError:
                raise UserError(f"line {number}: column {name} must be a number (SI), got {record[name]!r}",
                                file=str(path)) from None
        if materials is not None:
            materials.append(record["material"])
        rows.append(f"line {number}")
    n = len(rows)
    column = lambda name: np.asarray(values[name], float) if name in values else np.zeros(n)  # noqa: E731
    return ParticleState(path=path, position=np.column_stack([column("x"), column("y")]).reshape(n, 2),
                         radius=column("radius"), velocity=np.column_stack([column("vx"), column("vy")]).reshape(n, 2),
                         angular_velocity=column("omega"), angle=column("angle"), rows=rows, materials=materials)


_SECTION_HEADERS = {"Atoms", "Velocities", "Masses", "Ellipsoids", "Lines", "Triangles", "Bodies", "Bonds",
                    "Angles", "Dihedrals", "Impropers", "Pair", "PairIJ", "Bond", "Angle", "Dihedral", "Improper"}


def read_lammps_data(path: str | Path) -> ParticleState:
    """Disks of a LAMMPS data file (atom_style sphere, units si, 2D), sorted by atom id."""
    path = Path(path)
    text = path.read_text(errors="replace").splitlines()
    first = text[0] if text else ""
    units = re.search(r"units\s*=\s*(\w+)", first)
    if units and units.group(1) != "si":
        raise UserError(f"line 1: written with LAMMPS units {units.group(1)}; the workbench reads SI states "
                        "(write the file from a run with 'units si')", file=str(path))
    section = None
    atoms: dict[int, tuple[int, list[float]]] = {}
    velocities: dict[int, tuple[int, list[float]]] = {}
    for number, line in enumerate(text[1:], start=2):
        body, _, comment = line.partition("#")
        words = body.split()
        if not words:
            continue
        if words[0] in _SECTION_HEADERS:
            section = words[0]
            style = comment.strip()
            if section == "Atoms" and style and style != "sphere":
                raise UserError(f"line {number}: Atoms section of atom_style {style}; the workbench reads "
                                "atom_style sphere (id type diameter density x y z)", file=str(path))
            continue
        if section not in ("Atoms", "Velocities"):
            continue
        expected = 7
        if len(words) not in ((7, 10) if section == "Atoms" else (7,)):
            layout = ("id type diameter density x y z [ix iy iz]" if section == "Atoms"
                      else "id vx vy vz wx wy wz")
            raise UserError(f"line {number}: a {section} line of atom_style sphere has the columns {layout}, "
                            f"got {len(words)} values", file=str(path))
        try:
            atom = int(words[0])
            numbers = [float(word) for word in words[1:expected]]
        except ValueError:
            raise UserError(f"line {number}: {section} values must be numbers, got {' '.join(words)!r}",
                            file=str(path)) from None
        target = atoms if section == "Atoms" else velocities
        if atom in target:
            raise UserError(f"line {number}: atom {atom} is listed twice in the {section} section (first on line "
                            f"{target[atom][0]})", file=str(path))
        target[atom] = (number, numbers)
    if not atoms:
        raise UserError("has no Atoms section; give a LAMMPS data file of atom_style sphere (write_data)",
                        file=str(path))
    ids = sorted(atoms)
    stray = sorted(set(velocities) - set(atoms))
    if stray:
        raise UserError(f"line {velocities[stray[0]][0]}: velocity of atom {stray[0]}, which the Atoms section "
                        "does not list", file=str(path))
    a = np.array([atoms[i][1] for i in ids])  # type diameter density x y z
    v = np.array([velocities[i][1] if i in velocities else [0.0] * 6 for i in ids])  # vx vy vz wx wy wz
    return ParticleState(path=path, position=a[:, 3:5].copy(), radius=0.5 * a[:, 1], velocity=v[:, 0:2].copy(),
                         angular_velocity=v[:, 5].copy(), angle=np.zeros(len(ids)),
                         rows=[f"line {atoms[i][0]} (atom {i})" for i in ids])


# --------------------------------------------------------------------------------------------- checks
def _fail(state: ParticleState, what: str, bad: np.ndarray, detail, advice: str) -> None:
    bad = np.flatnonzero(bad)
    if len(bad) == 0:
        return
    problems = [f"{state.rows[i]}: {detail(i)}" for i in bad[:SHOWN_ROWS]]
    if len(bad) > SHOWN_ROWS:
        problems.append(f"... and {len(bad) - SHOWN_ROWS} more")
    raise UserError(f"{len(bad)} of {state.n} particles {what}; {advice}", file=str(state.path), problems=problems)


def _check_numbers(state: ParticleState) -> None:
    values = np.column_stack([state.position, state.radius, state.velocity, state.angular_velocity, state.angle])
    _fail(state, "have a value that is not a finite number", ~np.all(np.isfinite(values), axis=1),
          lambda i: f"values {values[i].tolist()}", "fix or remove those rows")
    _fail(state, "have a radius that is not positive", ~(state.radius > 0),
          lambda i: f"radius {state.radius[i]:g} m", "radii are in metres and must be positive")


def check_state(state: ParticleState, design, part) -> None:
    """Raise `UserError` unless the disks of ``state`` fit ``design`` and ``part`` (a `PartGeometry`) at t = 0."""
    import shapely
    from shapely.geometry import MultiPoint

    from workbench.fill import _solid_faces, distance_to_primitives
    from workbench.health import deepest_overlap
    from workbench.seeds import SIZE_RANGE

    g = design.granular
    if state.materials is not None:
        _fail(state, f"name a material other than granular.material {g.material!r}",
              np.array([name != g.material for name in state.materials]),
              lambda i: f"material {state.materials[i]!r}",
              "a design has one seed material: change the column or granular.material")
    pos, r = state.position, state.radius
    if g.size is not None and g.size.diameter is not None:
        lo, hi = (0.5 * f * g.size.diameter for f in SIZE_RANGE)
        _fail(state, f"have a radius outside {lo * 1e3:.4g}-{hi * 1e3:.4g} mm, the range granular.size "
                     f"(diameter {g.size.diameter * 1e3:.4g} mm) allows",
              (r < lo * (1 - 1e-9)) | (r > hi * (1 + 1e-9)), lambda i: f"radius {r[i] * 1e3:.4g} mm",
              "check the file's units (SI: metres) or change granular.size")
    xmin, ymin, xmax, ymax = part.domain
    outside = (pos[:, 0] < xmin) | (pos[:, 0] > xmax) | (pos[:, 1] < ymin) | (pos[:, 1] > ymax)
    centre = lambda i: f"centre ({pos[i, 0] * 1e3:.4g}, {pos[i, 1] * 1e3:.4g}) mm"  # noqa: E731
    _fail(state, f"lie outside the domain [{xmin * 1e3:.4g}, {ymin * 1e3:.4g}, {xmax * 1e3:.4g}, "
                 f"{ymax * 1e3:.4g}] mm", outside, centre,
          "check the file's units (SI: metres) and that it belongs to this part, or widen part.domain")
    walls = [prim for body in part.bodies for prim in body.primitives]
    gap = distance_to_primitives(pos, walls)
    region = MultiPoint([tuple(p) for p in pos]).convex_hull.buffer(1e-9)
    inside = np.zeros(len(pos), bool)
    for body in part.bodies:
        for face in _solid_faces(body, region):
            inside |= shapely.contains_xy(face, pos[:, 0], pos[:, 1])
    _fail(state, "lie inside a solid body", inside, centre,
          "the state does not fit this part (a moved or resized body?)")
    _fail(state, f"overlap a wall by more than {MAX_OVERLAP:.0%} of their radius", r - gap > MAX_OVERLAP * r,
          lambda i: f"overlap {(r[i] - gap[i]) * 1e3:.3g} mm of radius {r[i] * 1e3:.4g} mm at "
                    f"({pos[i, 0] * 1e3:.4g}, {pos[i, 1] * 1e3:.4g}) mm",
          "the state does not fit this part at t = 0 (was it saved with the wheel turned, or for other dimensions?)")
    depth, i, j = deepest_overlap(pos, r, np.arange(len(r)))
    if depth > MAX_OVERLAP:
        raise UserError(f"particles {state.rows[i]} and {state.rows[j]} overlap by {depth:.0%} of the smaller "
                        f"radius (at most {MAX_OVERLAP:.0%} is accepted: deeper overlaps fling seeds apart at the "
                        "first step); give a settled state", file=str(state.path))


def load_initial_state(design, part) -> ParticleState:
    """The checked disks of ``design.granular.initial_state`` for ``part``, or of the soil bin that
    ``design.granular.soil_bin`` prepares (`workbench.soil_bin`, cached)."""
    from workbench.soil_bin import check_bin_file, prepare_bin

    spec = design.granular.initial_state
    if spec is None:
        path, format = prepare_bin(design, part), "npz"
    else:
        path, format = design.initial_state_path, spec.format
    state = read_state(path, format)
    check_bin_file(design, part, path)  # a soil bin's file names the bin and soil it was settled for
    check_state(state, design, part)
    return state


__all__ = ["MAX_OVERLAP", "ParticleState", "check_state", "load_initial_state", "read_lammps_data", "read_state",
           "state_format"]
