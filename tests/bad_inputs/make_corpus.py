"""Write the DXF files of the bad-input corpus (and the binary, huge or machine-made design files), byte for
byte reproducibly.

    python tests/bad_inputs/make_corpus.py            # (re)writes the files next to this script

The drawings are written as minimal DXF R12 text by hand (no timestamps, no GUIDs), so running the script
twice gives identical bytes; the garbage is drawn from a seeded random generator.
"""
from __future__ import annotations

import random
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
FIRST_HANDLE = 0x100


def _tags(pairs: list[tuple[int, object]]) -> str:
    return "".join(f"{code:>3}\n{value}\n" for code, value in pairs)


def _line(layer: str, a: tuple[float, float], b: tuple[float, float]) -> list[tuple[int, object]]:
    return [(0, "LINE"), (8, layer), (10, a[0]), (20, a[1]), (30, 0.0), (11, b[0]), (21, b[1]), (31, 0.0)]


def _polyline(layer: str, points: list[tuple[float, float]], closed: bool) -> list[tuple[int, object]]:
    tags: list[tuple[int, object]] = [(0, "POLYLINE"), (8, layer), (66, 1), (10, 0.0), (20, 0.0), (30, 0.0),
                                      (70, 1 if closed else 0)]
    for x, y in points:
        tags += [(0, "VERTEX"), (8, layer), (10, x), (20, y), (30, 0.0)]
    return tags + [(0, "SEQEND"), (8, layer)]


def drawing(entities: list[list[tuple[int, object]]], insunits: int | None = 4) -> str:
    """A DXF R12 file with the given entities (handles numbered from 100 hex) and $INSUNITS."""
    header: list[tuple[int, object]] = [(0, "SECTION"), (2, "HEADER"), (9, "$ACADVER"), (1, "AC1009")]
    if insunits is not None:
        header += [(9, "$INSUNITS"), (70, insunits)]
    header += [(0, "ENDSEC"), (0, "SECTION"), (2, "ENTITIES")]
    body: list[tuple[int, object]] = []
    handle = FIRST_HANDLE
    for entity in entities:
        body += entity[:1] + [(5, f"{handle:X}")] + entity[1:]
        handle += 1
    return _tags(header + body + [(0, "ENDSEC"), (0, "EOF")])


def box_walls(layer: str = "WALLS") -> list[list[tuple[int, object]]]:
    """An open-top box 40 mm x 40 mm, floor centred on the origin (mm)."""
    corners = [(-20.0, 40.0), (-20.0, 0.0), (20.0, 0.0), (20.0, 40.0)]
    return [_line(layer, corners[k], corners[k + 1]) for k in range(3)]


BASE_DESIGN = """\
name: NAME
part:
  generator: box
  parameters:
    width: 40 mm
    height: 40 mm
granular:
  material: MATERIAL
  shape: disk
  size:
    diameter: 5 mm
  count: COUNT
run:
  duration: 0.05 s
analysis:
  transient: 0.01 s
output:
  video: false
"""


def design(name: str = "corpus_probe", material: str = "maize", count: str = "30") -> str:
    """The corpus's valid design (as design_ok.yaml) with one value replaced."""
    return BASE_DESIGN.replace("NAME", name).replace("MATERIAL", material).replace("COUNT", count)


def alias_bomb(levels: int = 9) -> str:
    """'Billion laughs': each list holds nine aliases of the one before (9**9 strings from ~500 bytes)."""
    lines = ['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for k in range(1, levels):
        lines.append(f"a{k}: &a{k} [" + ", ".join([f"*a{k - 1}"] * 9) + "]")
    return design() + "\n".join(lines) + "\n"


def merge_bomb(levels: int = 9) -> str:
    """Merge keys (<<:) that each merge nine copies of the mapping before."""
    lines = ["m0: &m0 {x: 1, y: 2}"]
    for k in range(1, levels):
        lines.append(f"m{k}: &m{k} {{<<: [" + ", ".join([f"*m{k - 1}"] * 9) + "]}")
    return design() + "\n".join(lines) + "\n"


def corpus() -> dict[str, bytes]:
    """File name -> content of every generated corpus file."""
    box = drawing(box_walls())
    rng = random.Random(20240601)
    files = {
        "dxf_box.dxf": box,
        "dxf_truncated.dxf": box[: len(box) // 2],
        "dxf_empty.dxf": "",
        "dxf_unmapped_layer.dxf": drawing(box_walls("SKETCH")),
        "dxf_huge_coordinates.dxf": drawing(box_walls() + [_line("WALLS", (0.0, 0.0), (3.0e12, 1.0))]),
        "dxf_nan_coordinates.dxf": drawing(box_walls()[:2] + [_line("WALLS", (20.0, 0.0), (float("nan"), 40.0))]),
        "dxf_zero_length.dxf": drawing([_line("WALLS", (5.0, 5.0), (5.0, 5.0)),
                                        _line("WALLS", (1.0, 2.0), (1.0, 2.0))]),
        "dxf_self_intersecting.dxf": drawing([_polyline("WALLS", [(-20.0, 0.0), (20.0, 40.0), (20.0, 0.0),
                                                                 (-20.0, 40.0)], closed=True)]),
        "dxf_unitless.dxf": drawing(box_walls(), insunits=0),
        "dxf_text_only.dxf": drawing([[(0, "TEXT"), (8, "WALLS"), (10, 0.0), (20, 0.0), (30, 0.0), (40, 2.5),
                                       (1, "the box goes here")]]),
    }
    files.update({
        "design_alias_bomb.yaml": alias_bomb(),
        "design_merge_bomb.yaml": merge_bomb(),
        "design_alias_cycle.yaml": design() + "loop: &loop [1, *loop]\n",
        "design_deep_nesting.yaml": design() + "deep: " + "[" * 10000 + "]" * 10000 + "\n",
        "design_deep_mapping.yaml": design() + "".join("  " * k + f"k{k}:\n" for k in range(200)) + "  " * 200 + "v\n",
        "design_huge_integer.yaml": design(count="9" * 5000),
        "design_long_name.yaml": design(name="n" * 300),
        "design_long_value.yaml": design(material="m" * 20_000),
        "study_alias_bomb.yaml": "design: design_ok.yaml\nvary:\n  parameters:\n    part.parameters.width: [30 mm, "
                                 "40 mm]\n" + alias_bomb().split("output:\n  video: false\n", 1)[1],
    })
    out = {name: text.encode("ascii") for name, text in files.items()}
    out["dxf_garbage.dxf"] = bytes(rng.randrange(256) for _ in range(4096))
    out["dxf_utf16.dxf"] = box.encode("utf-16")
    out["design_bin_of_another_design.npz"] = bin_of_another_design()
    out["design_binary.yaml"] = (b"\xff\xfe\x00part:\x9c\x80 generator: box\n"
                                 + bytes(rng.randrange(256) for _ in range(256)))
    return out


def bin_of_another_design() -> bytes:
    """A soil bin state file (npz: disks plus its ``soil_bin`` record) settled for a 600 x 120 mm bed of
    clay_loam_dry, written with fixed zip dates so the bytes do not change."""
    import io
    import json
    import zipfile

    import numpy as np

    xs = np.arange(0.006, 0.6, 0.012)
    position = np.array([(x, y) for y in (-0.114, -0.102) for x in xs])
    n = len(position)
    record = {"version": 1, "bin": {"x0": 0.0, "x1": 0.6, "floor": -0.12, "surface": 0.0, "wall_material": "steel"},
              "material": {"name": "clay_loam_dry"}, "bed": {"bulk_density": 2100.0, "particles": n}}
    arrays = {"position": position, "radius": np.full(n, 0.006), "velocity": np.zeros((n, 2)),
              "angular_velocity": np.zeros(n), "angle": np.zeros(n), "alive": np.ones(n, bool),
              "soil_bin": np.frombuffer(json.dumps(record, sort_keys=True).encode(), np.uint8)}
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_STORED) as archive:
        for key, value in arrays.items():
            member = io.BytesIO()
            np.lib.format.write_array(member, np.ascontiguousarray(value), allow_pickle=False)
            archive.writestr(zipfile.ZipInfo(f"{key}.npy", date_time=(1980, 1, 1, 0, 0, 0)), member.getvalue())
    return buf.getvalue()


def write(folder: Path = HERE) -> list[Path]:
    """Write every corpus file into ``folder``; return their paths."""
    paths = []
    for name, content in corpus().items():
        path = folder / name
        path.write_bytes(content)
        paths.append(path)
    return paths


if __name__ == "__main__":
    for written in write(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE):
        print(written)
