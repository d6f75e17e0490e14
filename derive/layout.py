"""Named vector layouts: the filter's state, its tunings and its sample, by part.

A kernel takes and returns whole layouts (one CasADi vector each); inside the model a
layout is split into named parts and joined back, so no code counts offsets. The
generator emits each layout as a C struct of `sepahrs_real` arrays (whose memory is
exactly the vector) and as named offsets in Python.
"""
from dataclasses import dataclass

import casadi as ca


@dataclass(frozen=True)
class Part:
    name: str
    size: int
    unit: str
    doc: str


class Layout:
    """An ordered set of named parts of a real vector."""

    def __init__(self, name, doc, parts):
        self.name = name          # the C type is sepahrs_<name>
        self.doc = doc
        self.parts = tuple(parts)
        names = [p.name for p in self.parts]
        assert len(set(names)) == len(names), f"{name}: duplicate part names"

    @property
    def size(self):
        return sum(p.size for p in self.parts)

    def offsets(self):
        """[(part, offset)] in order."""
        rows, start = [], 0
        for part in self.parts:
            rows.append((part, start))
            start += part.size
        return rows

    def split(self, vector):
        """{part name: slice of the vector}."""
        assert vector.numel() == self.size, f"{self.name}: {vector.numel()} entries, layout has {self.size}"
        return {part.name: vector[offset:offset + part.size] for part, offset in self.offsets()}

    def join(self, **values):
        """The vector from every part by name (a missing or extra part, or a wrong size, is an error)."""
        missing = [p.name for p in self.parts if p.name not in values]
        extra = sorted(set(values) - {p.name for p in self.parts})
        assert not missing and not extra, f"{self.name}: missing parts {missing}, unknown parts {extra}"
        entries = []
        for part in self.parts:
            value = ca.SX(values[part.name])
            assert value.numel() == part.size, f"{self.name}.{part.name}: {value.numel()} entries, not {part.size}"
            entries.append(ca.reshape(value, part.size, 1))
        return ca.vertcat(*entries)

    def updated(self, vector, **values):
        """The vector with some parts replaced."""
        return self.join(**dict(self.split(vector), **values))
