"""DXF builders and primitive comparison shared by the DXF tests (test_dxf, test_dxf_repairs)."""
from __future__ import annotations

import math

import ezdxf
import pytest

from workbench.geometry.primitives import Segment

TOL = 1e-9


def same(p, q, tol=TOL) -> bool:
    if type(p) is not type(q):
        return False
    if isinstance(p, Segment):
        return (math.dist(p.a, q.a) < tol and math.dist(p.b, q.b) < tol) or (
            math.dist(p.a, q.b) < tol and math.dist(p.b, q.a) < tol)
    if math.dist(p.center, q.center) > tol or abs(p.radius - q.radius) > tol:
        return False
    if p.is_full_circle or q.is_full_circle:
        return p.is_full_circle and q.is_full_circle
    if abs(abs(p.sweep) - abs(q.sweep)) * p.radius > tol:
        return False
    def grid(ends):
        return {tuple(round(c / tol) for c in e) for e in ends}

    return grid(p.endpoints) == grid(q.endpoints) \
        or [c for e in sorted(map(tuple, p.endpoints)) for c in e] == pytest.approx(
            [c for e in sorted(map(tuple, q.endpoints)) for c in e], abs=tol)


def assert_same_bodies(expected, got):
    assert sorted(b.name for b in expected) == sorted(b.name for b in got)
    by_name = {b.name: b for b in got}
    for body in expected:
        mine = list(by_name[body.name].primitives)
        assert len(mine) == len(body.primitives), body.name
        for prim in body.primitives:
            match = [k for k, q in enumerate(mine) if same(prim, q)]
            assert match, f"{body.name}: {prim} not found after import"
            mine.pop(match[0])


def new_doc(units=4):
    doc = ezdxf.new("R2010", setup=False)
    doc.units = units
    return doc


def save(doc, tmp_path, name="d.dxf"):
    path = tmp_path / name
    doc.saveas(path)
    return path
